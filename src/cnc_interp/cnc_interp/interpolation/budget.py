"""How many samples a run may have: its memory, estimated before anything is
allocated, against the memory this machine has available.

A run holds every sample in memory a few times over: the interpolator's
arrays (positions, velocities, segment, path position: about 64 bytes per
sample), each drive's outputs and the run's result (about 2 x 160 bytes),
the contour error and the summary's temporaries. ``bench/scale.py`` measures
the peak of ``cnc-batch`` and of the offline analysis at 10^4..10^6 samples
(README, "Scaling"); :data:`BYTES_PER_SAMPLE` is the larger of the two,
rounded up. A run whose estimate exceeds :data:`USABLE_FRACTION` of
``MemAvailable`` (``/proc/meminfo``) is refused with both figures and the
ways out, instead of ending in a MemoryError after minutes of work.
"""

from __future__ import annotations

BYTES_PER_SAMPLE = 3000  # bench/scale.py: cnc-batch about 470 B per added sample, cnc-analyze 990; margin for the graph
#: bench/scale.py: 1,420 (cnc-batch) and 1,970 bytes (cnc-analyze) per added segment with its sample; a
#: program of many moves shorter than the servo lag (a 20,000-point polyline of 6 um edges: 3.4 kB per
#: sample above the footprint, where each sample has about one segment) needs it beside the samples'
BYTES_PER_SEGMENT = 2000
#: what a run needs whatever its size, beyond the footprint of a small one: the contour error's pair
#: passes (cnc_analysis.metrics.path_table.PAIR_CHUNK pairs, about 30 MB, filled only when many segments
#: lie within each sample's servo lag: an O-word loop of 10^4 moves of 1.4 um peaked 12.7 MB above the
#: per-sample and per-segment terms, tests/analysis/test_memory_bound.py)
WORKING_BYTES = 40_000_000
USABLE_FRACTION = 0.8


def available_bytes() -> int | None:
    """``MemAvailable`` of /proc/meminfo [bytes], None where there is none."""
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        return None
    return None


def _gb(b: float) -> str:
    return f"{b / 1e9:.1f} GB" if b >= 1e8 else f"{b / 1e6:.0f} MB"


def estimate_bytes(n_samples: int, n_segments: int = 0) -> float:
    """The memory [bytes] a run of ``n_samples`` samples over ``n_segments``
    program segments needs above the interpreter's own footprint."""
    return WORKING_BYTES + float(n_samples) * BYTES_PER_SAMPLE + float(n_segments) * BYTES_PER_SEGMENT


def check_samples(n_samples: int, ts_s: float, what: str = "the run", n_segments: int = 0) -> None:
    """Refuse (ValueError) a run of ``n_samples`` samples (over ``n_segments``
    segments) that cannot fit in memory."""
    need = estimate_bytes(n_samples, n_segments)
    avail = available_bytes()
    if avail is None or need <= USABLE_FRACTION * avail:
        return
    raise ValueError(
        f"{what} has {n_samples:,} samples ({n_samples * ts_s:,.1f} s of machine time at Ts = {ts_s * 1e3:.4g} ms) "
        f"and needs about {_gb(need)} of memory ({WORKING_BYTES / 1e6:.0f} MB of working passes, "
        f"{BYTES_PER_SAMPLE} bytes per sample"
        + (f", {BYTES_PER_SEGMENT} per segment of {n_segments:,}" if n_segments else "")
        + f"), but {_gb(avail)} are available; "
        f"lengthen Ts (--ts-rule fixed --ts MS, or a larger --chord-tol), raise the feed or shorten the program "
        f"(at most about {max(0, int((USABLE_FRACTION * avail - WORKING_BYTES) / BYTES_PER_SAMPLE)):,} samples fit)"
    )

"""Progress bars for long runs (the graph runner, parameter studies).

A thin wrapper of tqdm that shows a bar only when it is drawn on a terminal:
piped or logged output (CI, ``> log.txt``, pytest) stays clean. It can be
forced off by the caller (``enabled=False``, e.g. from a ``--quiet`` option)
or for a whole session with the environment variable ``CNC_PROGRESS=0``
(``CNC_PROGRESS=1`` forces it on). No global state: each call returns its own
bar.

    from cnc_analysis.presentation.progress import progress

    for feed in progress(feeds, desc="feeds", unit="run"):
        ...
    with progress(total=n_samples, desc="samples", unit="sample") as bar:
        bar.update(k_done)
"""

from __future__ import annotations

import os
import sys

from tqdm import tqdm

ENV = "CNC_PROGRESS"


def is_enabled(enabled: bool | None = None, file=None) -> bool:
    """Whether a bar is drawn: ``enabled`` if given, else ``$CNC_PROGRESS``
    (0/1, off/on, no/yes, false/true), else whether ``file`` (default stderr)
    is a terminal."""
    if enabled is not None:
        return bool(enabled)
    env = os.environ.get(ENV, "").strip().lower()
    if env in ("0", "off", "no", "false"):
        return False
    if env in ("1", "on", "yes", "true"):
        return True
    f = sys.stderr if file is None else file
    try:
        return bool(f.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


def progress(
    iterable=None,
    *,
    total=None,
    desc: str | None = None,
    unit: str = "it",
    enabled: bool | None = None,
    file=None,
    **tqdm_kwargs,
) -> tqdm:
    """A tqdm bar over ``iterable`` (or a manual bar of ``total`` steps),
    disabled unless :func:`is_enabled`. Iterating or ``update()`` on a
    disabled bar costs next to nothing."""
    f = sys.stderr if file is None else file
    return tqdm(
        iterable,
        total=total,
        desc=desc,
        unit=unit,
        file=f,
        disable=not is_enabled(enabled, f),
        dynamic_ncols=True,
        leave=tqdm_kwargs.pop("leave", False),
        **tqdm_kwargs,
    )

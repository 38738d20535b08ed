"""The live view's command-line options, shared by cnc-sim, cnc-replay and
cnc-analyze (``--live [PORT]``, ``--live-wait``, ``--live-magnify``)."""

from __future__ import annotations

import argparse

from cnc_analysis.live.core import DEFAULT_MAGNIFY

DEFAULT_PORT = 8765  # Foxglove's usual WebSocket port
HOST = "127.0.0.1"  # the live view listens on this host only


def _port(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"port must be a whole number within 0..65535, got {text!r}") from None


def add_live_arguments(ap) -> None:
    g = ap.add_argument_group("live view (Foxglove)")
    g.add_argument(
        "--live",
        nargs="?",
        type=_port,
        const=DEFAULT_PORT,
        default=None,
        metavar="PORT",
        help=f"serve the run live to Foxglove on ws://{HOST}:PORT (default port {DEFAULT_PORT}; "
        "0 picks a free one); every sample in the plot channels, about 60 scene frames a second",
    )
    g.add_argument(
        "--live-wait",
        type=float,
        default=0.0,
        metavar="S",
        help="hold the run up to S seconds (at most 15) until a client subscribes (default 0: do not wait)",
    )
    g.add_argument(
        "--live-magnify",
        type=float,
        default=DEFAULT_MAGNIFY,
        metavar="M",
        help=f"contour error magnification of the scene's table path (default {DEFAULT_MAGNIFY:g})",
    )


def check_live_arguments(args) -> int | None:
    """The port the live view will listen on (a free one for 0), or None
    without ``--live``; ValueError in one line naming the option."""
    port = getattr(args, "live", None)
    if port is None:
        return None
    wait = getattr(args, "live_wait", 0.0)
    if not 0.0 <= wait <= 15.0:
        raise ValueError(f"--live-wait must be within 0..15 [s], got {wait:g}")
    mag = getattr(args, "live_magnify", DEFAULT_MAGNIFY)
    if not (mag > 0 and mag < float("inf")):
        raise ValueError(f"--live-magnify must be a number > 0, got {mag:g}")
    from cnc_analysis.live.server import check_port  # lazy: foxglove-sdk loads only with --live

    return check_port(port, HOST, "--live")


def live_node_parameters(args, port: int | None) -> list[str]:
    """The analysis node's ``-p`` arguments for the live view."""
    if port is None:
        return []
    return [
        "-p",
        f"live_port:={int(port)}",
        "-p",
        f"live_wait_s:={float(args.live_wait)!r}",
        "-p",
        f"live_magnify:={float(args.live_magnify)!r}",
    ]

"""The live view's server: foxglove-sdk's WebSocket server in the analysis
process, fed from the analysis' block processing (the messages themselves
are :mod:`cnc_analysis.live.core`'s).

The analysis hands each block of newly complete samples to :meth:`LiveView.push`
(a copy of its columns into a bounded queue, never a wait); a thread of
this object's own, at normal priority, turns the blocks into messages and
logs them on the server's channels. Nothing the analysis does for the bag,
the acknowledgements or the summary waits for it: when the viewer cannot keep
up, whole blocks are dropped from the display (counted, and said in the live
summary and the node's log), never from the bag. No encoding is done for a
channel no client subscribes to.

foxglove-sdk is imported only here, when ``--live`` asks for it.
"""

from __future__ import annotations

import json
import queue
import socket
import threading
import time
from pathlib import Path

import numpy as np

from cnc_analysis.live import core

QUEUE_BLOCKS = 4096  # blocks waiting for the live thread (a block is CE_BLOCK samples or fewer)
BACKLOG = 65536  # messages buffered per client by the server before the oldest is dropped
PATH_REPEAT_S = 2.0  # the programmed path is logged again this often (and to every new subscriber)
MAX_WAIT_S = 15.0  # --live-wait: at most this long (the analysis names a node stalled after 20 s without a sample)


def check_port(port: int, host: str = "127.0.0.1", option: str = "--live") -> int:
    """``port`` if it can be listened on at ``host`` (0: a free one, returned);
    else ValueError naming ``option`` in one line."""
    try:
        port = int(port)
    except (TypeError, ValueError):
        raise ValueError(f"{option}: port must be a whole number within 0..65535, got {port!r}") from None
    if not 0 <= port <= 65535:
        raise ValueError(f"{option}: port must be within 0..65535, got {port}")
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    try:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind((host, port))
        return s.getsockname()[1]
    except OSError as exc:
        raise ValueError(
            f"{option}: cannot listen on {host}:{port} ({exc.strerror or exc}); "
            "is another live view or program using that port? (--live 0 picks a free one)"
        ) from None
    finally:
        s.close()


class _Listener:
    """foxglove-sdk's ServerListener: note subscriptions (called from the server's threads)."""

    def __init__(self, view: LiveView):
        self.view = view

    def on_subscribe(self, client, channel) -> None:
        self.view._subscribed(channel.topic)

    def on_unsubscribe(self, client, channel) -> None:
        return None


class LiveView:
    """The WebSocket server and its channels for one run (see the module docstring)."""

    def __init__(
        self,
        port: int,
        namespace: str = "/",
        wait_s: float = 0.0,
        magnify: float = core.DEFAULT_MAGNIFY,
        host: str = "127.0.0.1",
        log=print,
    ):
        import foxglove  # only with --live

        if not magnify > 0:
            raise ValueError(f"live_magnify must be > 0, got {magnify}")
        self.magnify = float(magnify)
        self.wait_s = min(max(0.0, float(wait_s)), MAX_WAIT_S)
        self.log = log
        self.topics = {name: core.live_topic(name, namespace) for name in core.LIVE_CHANNELS}
        self.ctx = foxglove.Context()
        ch = lambda name, schema: foxglove.Channel(self.topics[name], schema=schema, context=self.ctx)  # noqa: E731
        with open(_schema_path("SceneUpdate")) as f:
            scene_schema = json.load(f)
        self.ch = {
            "path": ch("path", scene_schema),
            "scene": ch("scene", scene_schema),
            "samples": ch("samples", core.SAMPLE_SCHEMA),
            "diagnostics": ch("diagnostics", core.DIAGNOSTICS_SCHEMA),
            "summary": ch("summary", core.SUMMARY_SCHEMA),
        }
        self._sub_event = threading.Event()  # a client subscribed to the samples
        self._path_due = threading.Event()
        try:
            self.server = foxglove.start_server(
                name="cnc live view",
                host=host,
                port=int(port),
                context=self.ctx,
                server_listener=_Listener(self),  # type: ignore[arg-type]
                message_backlog_size=BACKLOG,
            )
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types
            raise ValueError(f"live view: cannot listen on {host}:{port}: {exc}") from None
        self.port = self.server.port
        self.url = f"ws://{host}:{self.port}"
        self.q: queue.Queue = queue.Queue(maxsize=QUEUE_BLOCKS)
        self.dropped = 0
        self.t_wait0: float | None = None
        self.run: tuple | None = None  # (program, ts_ns, segment, path_s, circle, name), set by set_run
        self.path_msg: str | None = None
        self.lag_m = 0.0
        self.frames = core.FrameStride()
        self.trail_id = 0
        self.last_frame_k: int | None = None
        self.last_t_ns = 0
        self.late_base: int | None = None
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._loop, name="live-view", daemon=True)
        self.thread.start()
        log(f"live view: {self.url} (Foxglove: Open connection > Foxglove WebSocket)")

    # ------------------------------------------------------------ from the analysis (its thread)
    def set_run(self, program, ts_ns: int, segment, path_s, name: str = "") -> None:
        arc = program.circle() if program.is_single_circle or program.circle_pair() is not None else None
        circle = None if arc is None else (float(arc.center[0]), float(arc.center[1]), float(arc.radius))
        self.run = (program, int(ts_ns), segment, path_s, circle, name)
        self.path_msg = json.dumps(core.path_update(program, name))
        self._path_due.set()

    def set_lag(self, lag_m: float) -> None:
        self.lag_m = float(lag_m)

    def ready(self) -> bool:
        """False while ``wait_s`` asks to hold the run for a client (until one
        subscribes to the samples, or the wait is over)."""
        if self.wait_s <= 0 or self._sub_event.is_set():
            return True
        if self.t_wait0 is None:
            self.t_wait0 = time.monotonic()
            self.log(
                f"live view: holding the run up to {self.wait_s:g} s for a client to subscribe to "
                f"{self.topics['samples']}"
            )
        return time.monotonic() - self.t_wait0 >= self.wait_s

    def push(self, lo: int, sp, enc, table, dac, cur, ce, last: bool = False, late_ms=None) -> None:
        """Samples lo .. lo + n - 1 (columns as :func:`core.sample_messages`);
        copied here, never waited for."""
        item = (
            "block",
            lo,
            np.array(sp),
            np.array(enc),
            np.array(table),
            np.array(dac),
            np.array(cur),
            np.array(ce),
            last,
            None if late_ms is None else np.array(late_ms),
        )
        try:
            self.q.put_nowait(item)
        except queue.Full:
            self.dropped += 1
            if self.dropped == 1:
                self.log("live view: the viewer cannot keep up; dropping blocks from the display (never from the bag)")

    def arrival_lateness(self, k, recv_ns) -> np.ndarray:
        """Realtime: each setpoint's arrival lateness [ms] (:func:`core.arrival_lateness_ms`)."""
        assert self.run is not None, "set_run comes first"
        late, self.late_base = core.arrival_lateness_ms(k, recv_ns, self.run[1], self.late_base)
        return late

    def diagnostics(self, t_ns: int, statuses) -> None:
        try:
            self.q.put_nowait(("diag", core.diagnostics_message(t_ns, statuses)))
        except queue.Full:
            self.dropped += 1

    def finish(self, summary: dict | None, n: int, complete: int, interrupted: bool) -> None:
        msg = ("summary", summary, n, complete, interrupted)
        try:
            self.q.put(msg, timeout=1.0)
        except queue.Full:
            self.dropped += 1

    def close(self, timeout_s: float = 5.0) -> None:
        """Log what is queued (at most ``timeout_s``), then stop the server."""
        self.q.put(("stop",))
        self.thread.join(timeout=timeout_s)
        self._stop.set()
        time.sleep(0.3)  # let the server's sender pass on what was logged last
        try:
            self.server.stop()
        except Exception:  # noqa: BLE001 - stopping is best effort
            pass

    # ------------------------------------------------------------ the server's threads
    def _subscribed(self, topic: str) -> None:
        if topic == self.topics["samples"]:
            self._sub_event.set()
        if topic == self.topics["path"]:
            self._path_due.set()

    # ------------------------------------------------------------ the live thread
    def _loop(self) -> None:
        next_path = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if self.path_msg is not None and (self._path_due.is_set() or now >= next_path):
                self._path_due.clear()
                next_path = now + PATH_REPEAT_S
                if self.ch["path"].has_sinks():
                    self.ch["path"].log(self.path_msg, log_time=0)
            try:
                item = self.q.get(timeout=0.05)
            except queue.Empty:
                continue
            kind = item[0]
            if kind == "stop":
                return
            try:
                if kind == "block":
                    self._block(*item[1:])
                elif kind == "diag":
                    if self.ch["diagnostics"].has_sinks():
                        self.ch["diagnostics"].log(_dumps(item[1]), log_time=self.last_t_ns)
                elif kind == "summary":
                    _, summary, n, complete, interrupted = item
                    self.ch["summary"].log(
                        _dumps(core.summary_message(summary, n, complete, self.dropped, interrupted)),
                        log_time=self.last_t_ns,
                    )
            except Exception as exc:  # noqa: BLE001 - the display must never end the run
                self.log(f"live view: {type(exc).__name__}: {exc}")

    def _block(self, lo, sp, enc, table, dac, cur, ce, last, late_ms) -> None:
        assert self.run is not None, "set_run comes first"
        program, ts_ns, segment, path_s, circle, _name = self.run
        n = sp.shape[0]
        hi = lo + n - 1
        self.last_t_ns = hi * ts_ns
        samples = self.ch["samples"]
        if samples.has_sinks():
            for i, text in enumerate(core.sample_messages(lo, ts_ns, sp, enc, table, dac, cur, ce, circle, late_ms)):
                samples.log(text, log_time=(lo + i) * ts_ns)
        ks = self.frames.frames(time.monotonic(), lo, hi + 1, last=last)
        if not ks.size or not self.ch["scene"].has_sinks():
            if ks.size:
                self.last_frame_k, self._prev_point = int(ks[-1]), None
            return
        for k in ks.tolist():
            # the trail piece: from the previous frame's sample (if in this block, else its point) to this one
            prev = self.last_frame_k if self.last_frame_k is not None and self.last_frame_k >= lo else lo
            idx = core.trail_indices(prev, k)
            trail = core.magnified_points(program, table[idx - lo], segment[idx], path_s[idx], self.lag_m, self.magnify)
            if (self.last_frame_k is None or self.last_frame_k < lo) and self._prev_point is not None:
                trail = np.vstack([self._prev_point[None, :], trail])
            self._prev_point = trail[-1].copy()
            self.last_frame_k = k
            self.trail_id += 1
            i = k - lo
            self.ch["scene"].log(
                _dumps(core.scene_frame(k, ts_ns, sp[i], table[i], trail, self.trail_id)), log_time=k * ts_ns
            )

    _prev_point: np.ndarray | None = None


def _dumps(obj) -> str:
    return json.dumps(obj, allow_nan=False)


def _schema_path(name: str):

    return Path(__file__).with_name("schemas") / f"{name}.json"

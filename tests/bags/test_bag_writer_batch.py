"""The analysis' background bag writer writes each batch of
messages straight into rosbags' MCAP chunk. Its bag must be the one rosbags'
own ``Writer.write`` makes of the same messages, byte for byte: the .mcap
file (records, chunks, indexes, statistics) and metadata.yaml, through
chunk boundaries, checkpoints and messages whose times go backwards."""

import random

import pytest

pytestmark = pytest.mark.timeout(120)


def _messages(n: int, seed: int = 7) -> list[tuple[str, int, bytes]]:
    """A run's mix: data topics at about 2.65 kHz with jitter (log times
    not monotonic), now and then a long diagnostics message."""
    from cnc_analysis.io.bags import RUN_TOPICS

    rng = random.Random(seed)
    topics = list(RUN_TOPICS)
    out = []
    t = 1_797_000_000_000_000_000
    for i in range(n):
        t += rng.randrange(0, 400_000)
        topic = rng.choice(topics)
        size = rng.choice((88, 96, 104, 1500, 12)) if i % 31 else 20_000
        out.append((topic, t - rng.randrange(0, 50_000), rng.randbytes(size)))
    return out


def _record(path, msgs, background: bool, checkpoint_every: int):
    from cnc_analysis.io.bags import BagRecorder

    rec = BagRecorder(path, background=background)
    for i, (topic, t_ns, data) in enumerate(msgs):
        rec.write(topic, t_ns, data)
        if i % checkpoint_every == checkpoint_every - 1:
            rec.checkpoint()
    rec.close()
    return rec


@pytest.mark.slow
def test_batched_bag_is_rosbags_own_bytes(tmp_path):
    msgs = _messages(3000)
    assert sum(len(d) for _, _, d in msgs) > 2 * 2**20  # more than two of rosbags' 1 MiB chunks
    ref = _record(tmp_path / "ref" / "bag", msgs, background=False, checkpoint_every=1111)
    got = _record(tmp_path / "bg" / "bag", msgs, background=True, checkpoint_every=1111)
    assert got._fast, "rosbags' MCAP writer no longer has the attributes the batch writer keeps"
    ref_mcap, got_mcap = (p / "bag" / "bag.mcap" for p in (tmp_path / "ref", tmp_path / "bg"))
    assert got_mcap.read_bytes() == ref_mcap.read_bytes()
    assert (tmp_path / "bg" / "bag" / "metadata.yaml").read_text() == \
        (tmp_path / "ref" / "bag" / "metadata.yaml").read_text()
    assert got.counts == ref.counts
    assert got.writer_cpu_s is not None and got.writer_cpu_s >= 0.0


def test_batched_bag_reads_back_every_message(tmp_path):
    """rosbags' reader gets every message back, in log-time order."""
    from rosbags.rosbag2 import Reader

    msgs = _messages(500, seed=3)
    _record(tmp_path / "bag", msgs, background=True, checkpoint_every=10_000)
    with Reader(tmp_path / "bag") as r:
        back = [(c.topic, t, bytes(d)) for c, t, d in r.messages()]
    assert sorted(back, key=lambda m: m[1]) == back
    from cnc_ros import contract as c

    # the bag holds the fully qualified names (the root namespace here) of the contract's topics
    assert sorted(back) == sorted((c.qualified(t), t_ns, d) for t, t_ns, d in msgs)


def test_writer_error_reaches_the_caller(tmp_path):
    """A failure in the writer thread is raised in the caller's thread, never lost."""
    from cnc_analysis.io.bags import BagRecorder

    rec = BagRecorder(tmp_path / "bag", background=True)
    rec.counts["/not/recorded"] = 0
    rec.write("/not/recorded", 1, b"x")  # no connection: the thread fails on it
    with pytest.raises(RuntimeError, match="writing the bag"):
        rec.close()

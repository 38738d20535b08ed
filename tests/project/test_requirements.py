"""The two sets of pins, ROS 2 Jazzy (requirements.txt, the default) and
Kilted (requirements-kilted.txt), differ in the ROS wheels alone: every
other distribution is pinned in both, at the same version, so a Kilted venv
runs the same code and tests."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: the ROS 2 wheels' names on PyPI: ros-jazzy-<pkg> (Jazzy), ros-<pkg> (Kilted)
ROS_WHEEL = re.compile(r"^ros-(jazzy-)?[a-z0-9-]+$")


def pins(name: str) -> dict[str, str]:
    out = {}
    for line in (ROOT / name).read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            dist, _, version = line.partition("==")
            assert version, f"{name}: {line!r} is not pinned with =="
            out[dist.strip().lower()] = version.strip()
    return out


def test_both_pin_files_pin_the_same_non_ros_distributions():
    jazzy, kilted = pins("requirements.txt"), pins("requirements-kilted.txt")
    other_j = {d: v for d, v in jazzy.items() if not ROS_WHEEL.match(d)}
    other_k = {d: v for d, v in kilted.items() if not ROS_WHEEL.match(d)}
    assert other_j == other_k


def test_each_file_pins_one_ros_distribution():
    jazzy, kilted = pins("requirements.txt"), pins("requirements-kilted.txt")
    ros_j = [d for d in jazzy if ROS_WHEEL.match(d)]
    ros_k = [d for d in kilted if ROS_WHEEL.match(d)]
    assert ros_j and all(d.startswith("ros-jazzy-") for d in ros_j)
    assert ros_k and not any(d.startswith("ros-jazzy-") for d in ros_k)
    # the same ROS packages in both: ros-jazzy-<pkg> against ros-<pkg>
    assert sorted(d.removeprefix("ros-jazzy-") for d in ros_j) == sorted(d.removeprefix("ros-") for d in ros_k)

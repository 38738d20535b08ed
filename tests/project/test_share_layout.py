"""What the packages install under share/: every shipped program (the README
names them) and the Foxglove layout, as the source tree holds them."""

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SHARE = Path(sys.prefix) / "share/cnc_bringup"


def readme_programs() -> list[str]:
    text = (ROOT / "README.md").read_text()
    m = re.search(r"installed to `share/cnc_bringup/programs/`: ([^)]*)\)", text)
    assert m, "the README lists the installed programs"
    return sorted(re.findall(r"`([^`]+)`", m.group(1)))


def test_every_shipped_program_is_installed_and_listed_in_the_readme():
    src = sorted(p.name for p in (ROOT / "src/cnc_bringup/cnc_bringup/programs").iterdir() if p.is_file())
    installed = sorted(p.name for p in (SHARE / "programs").iterdir())
    assert "laser_plate.dxf" in src
    assert installed == src == readme_programs()
    for name in src:
        assert (SHARE / "programs" / name).read_bytes() == (ROOT / "src/cnc_bringup/cnc_bringup/programs" / name).read_bytes()


def test_the_foxglove_layout_is_installed():
    assert sorted(p.name for p in (SHARE / "foxglove").iterdir()) == ["cnc.json"]

"""Each package's package.xml declares exactly what its code imports, so that
``rosdep install --from-paths src`` and colcon see every dependency.

The imports come from an AST scan of the package's modules (every ``import``
and ``from ... import``, also those inside functions) and of its launch files;
the standard library and relative imports are left out. A ROS package's
Python module has the package's name (``rclpy``, ``std_msgs``, ...); the
other modules map to rosdep keys as below. Modules with no rosdep key are
installed by pip from requirements.txt (PIP_ONLY) and must be pinned there.
"""

import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("cnc_interp", "cnc_axis_drive", "cnc_analysis", "cnc_bringup")

#: Python module -> rosdep key (rosdistro's rosdep/python.yaml) for non-ROS modules
ROSDEP_KEY = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "matplotlib": "python3-matplotlib",
    "yaml": "python3-yaml",
    "tqdm": "python3-tqdm",
    "numba": "python3-numba",
    "shapely": "python3-shapely",
}
#: Python module -> the PyPI distribution requirements.txt pins (no rosdep key)
PIP_ONLY = {"rosbags": "rosbags", "mcap": "mcap", "ezdxf": "ezdxf", "ruckig": "ruckig", "toppra": "toppra",
            "foxglove": "foxglove-sdk"}
#: pip-only modules that only a reference for the tests and benches imports
#: (module -> that reference module): never reached from the package's own code
TEST_REFERENCES = {"toppra": "cnc_interp.planner.reference"}
#: dependencies no module imports, and why they are declared
NOT_IMPORTED = {
    "cnc_bringup": {"ros2launch": "the `ros2 launch` command for launch/*.launch.py"},
}
#: ROS packages whose Python module is named differently
ROS_MODULES = {"launch_ros": "launch_ros", "launch": "launch"}


def _imports(pkg: str):
    """``(file, full module name)`` of every import in one package (relative
    ones resolved: ``from .reference import x`` in cnc_interp/planner/ is
    ``cnc_interp.planner.reference``)."""
    base = ROOT / "src" / pkg
    files = sorted((base / pkg).rglob("*.py")) + sorted((base / "launch").glob("*.py"))
    for f in files:
        here = list(f.relative_to(base).with_suffix("").parts)
        for node in ast.walk(ast.parse(f.read_text(), str(f))):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module]
            elif isinstance(node, ast.ImportFrom):
                parent = ".".join(here[: len(here) - node.level])
                names = [f"{parent}.{node.module}" if node.module else f"{parent}.{a.name}" for a in node.names]
            else:
                continue
            for n in names:
                yield f, n


def imported_modules(pkg: str) -> dict[str, str]:
    """Top-level module -> first file importing it, for one package."""
    found: dict[str, str] = {}
    for f, n in _imports(pkg):
        top = n.split(".")[0]
        if top not in sys.stdlib_module_names and top != pkg:
            found.setdefault(top, str(f.relative_to(ROOT)))
    return found


def declared(pkg: str) -> set[str]:
    root = ET.parse(ROOT / "src" / pkg / "package.xml").getroot()
    return {e.text.strip() for tag in ("depend", "exec_depend") for e in root.findall(tag)}


def key_of(module: str) -> str | None:
    if module in PIP_ONLY:
        return None
    return ROSDEP_KEY.get(module, ROS_MODULES.get(module, module))


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_xml_declares_every_import(pkg):
    deps = declared(pkg)
    missing = {f"{key_of(m)} (import {m} in {where})" for m, where in imported_modules(pkg).items()
               if key_of(m) is not None and key_of(m) not in deps}
    assert not missing, f"{pkg}/package.xml lacks: {sorted(missing)}"


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_xml_declares_nothing_unused(pkg):
    used = {key_of(m) for m in imported_modules(pkg)} | set(NOT_IMPORTED.get(pkg, {}))
    extra = declared(pkg) - used
    assert not extra, f"{pkg}/package.xml declares what no module imports: {sorted(extra)}"


@pytest.mark.parametrize("pkg", PACKAGES)
def test_pip_only_modules_are_pinned_and_named_in_package_xml(pkg):
    pins = {re.split(r"[=<>~ ]", line, maxsplit=1)[0].lower()
            for line in (ROOT / "requirements.txt").read_text().splitlines() if line and not line.startswith("#")}
    text = (ROOT / "src" / pkg / "package.xml").read_text()
    for m in imported_modules(pkg):
        if m in PIP_ONLY:
            assert PIP_ONLY[m] in pins, f"{m} (imported by {pkg}) is not pinned in requirements.txt"
            assert re.search(rf"<!--[^>]*pip[^>]*\b{PIP_ONLY[m]}\b", text), f"{pkg}/package.xml does not name {m} as pip-only"


@pytest.mark.slow
@pytest.mark.parametrize("pkg", PACKAGES)
def test_test_references_stay_out_of_the_packages_code(pkg):
    """A test reference (toppra) is imported by its reference module alone, no
    module of any package imports that module, and package.xml names it with
    the tests, so that a user's install needs it not."""
    text = (ROOT / "src" / pkg / "package.xml").read_text()
    for mod, ref in TEST_REFERENCES.items():
        users = {f for f, n in _imports(pkg) if n.split(".")[0] == mod}
        if not users:
            continue
        ref_file = ROOT / "src" / pkg / (ref.replace(".", "/") + ".py")
        assert users == {ref_file}, f"{mod} imported outside {ref}: {sorted(map(str, users))}"
        for other in PACKAGES:
            importers = {f for f, n in _imports(other) if n == ref or n.startswith(ref + ".")}
            assert not importers, f"{ref} (a test reference) imported by {sorted(map(str, importers))}"
        assert re.search(rf"<test_depend>.*?<!--[^>]*test[^>]*pip[^>]*\b{mod}\b", text, re.S), \
            f"{pkg}/package.xml does not name {mod} as a pip-only test reference"


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_xml_is_a_format3_ament_python_package(pkg):
    root = ET.parse(ROOT / "src" / pkg / "package.xml").getroot()
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == pkg
    assert root.find("export").findtext("build_type") == "ament_python"
    assert (ROOT / "src" / pkg / "resource" / pkg).is_file()


def test_the_scan_sees_imports_inside_functions():
    # rosbags and matplotlib are imported inside functions (io.bags, presentation)
    mods = imported_modules("cnc_analysis")
    assert {"rosbags", "matplotlib", "rclpy", "numpy"} <= set(mods)
    assert "json" not in mods and "cnc_analysis" not in mods

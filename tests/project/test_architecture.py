"""The layers as docs/architecture.md draws them, checked on the source.

Every import of every module under src/ is read from its syntax tree (at
module level and inside functions alike) and resolved to this project's
modules. Then:

- there is no import loop between modules (a cycle of any length);
- the packages depend on each other only downwards, as each package.xml
  declares: ``cnc_base`` (shared vocabulary) <- ``cnc_ros`` (the graph's
  vocabulary) <- ``cnc_interp`` <- ``cnc_axis_drive`` <- ``cnc_analysis`` <-
  ``cnc_bringup``; so colcon finds no package cycle either;
- no core module imports rclpy or ``cnc_ros``: the cores run without ROS.
  The bag adapters (``cnc_analysis.io``, ``cnc_analysis.cli``) and the live
  view (``cnc_analysis.live``) may use the contract's topic names and CDR
  encoders, which load without rclpy;
- inside ``cnc_analysis`` the sub-packages are layered
  (model < metrics < simulation < advice < io < presentation < live < cli, nodes);
- inside ``cnc_interp`` (program < curves < rs274, drawing < planner <
  interpolation < runspec < node);
- an import inside a function carries a comment, on its line or the line
  before, saying why (a heavy or optional library kept out of a core import,
  or an order of loading);
- no module imports another module's private (``_name``) names;
- mypy's ``files`` and ``mypy_path`` name every package.
"""

from __future__ import annotations

import ast
import functools
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src"
PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / p.name / "__init__.py").is_file())

#: package -> the packages it may import (its package.xml's exec_depend on this project)
ALLOWED = {
    "cnc_base": set(),
    "cnc_ros": {"cnc_base"},
    "cnc_interp": {"cnc_base", "cnc_ros"},
    "cnc_axis_drive": {"cnc_base", "cnc_interp", "cnc_ros"},
    "cnc_analysis": {"cnc_base", "cnc_interp", "cnc_axis_drive", "cnc_ros"},
    "cnc_bringup": {"cnc_base", "cnc_interp", "cnc_axis_drive", "cnc_analysis", "cnc_ros"},
}
#: modules that are ROS nodes or start them (they may import cnc_ros and rclpy); everything else is core
NODE_MODULES = re.compile(r"^(cnc_ros(\..*)?|cnc_interp\.node(\..*)?|cnc_axis_drive\.axis_drive_node|"
                          r"cnc_analysis\.nodes(\..*)?|cnc_bringup(\..*)?)$")
#: adapters of the rosbag2 file format and the commands around them: they may use the
#: contract's topic names and CDR (cnc_ros.contract, cnc_ros.cdr), never rclpy
BAG_ADAPTERS = re.compile(r"^cnc_analysis\.(io|cli|live)(\..*)?$")
PURE_ROS_VOCABULARY = ("cnc_ros", "cnc_ros.contract", "cnc_ros.cdr")
#: layers inside a package, lowest first; a module may import its own layer or lower ones
LAYERS = {
    "cnc_interp": [["program"], ["curves"], ["rs274", "drawing"], ["planner"],
                   ["interpolation"], ["runspec"], ["node"]],
    "cnc_analysis": [["model"], ["metrics"], ["simulation"], ["advice"], ["io"], ["presentation"], ["live"],
                     ["cli", "nodes"]],
}


def _module_name(path: Path) -> str:
    rel = path.relative_to(SRC).with_suffix("")
    parts = rel.parts[1:]  # src/<pkg>/<pkg>/...: drop the distribution folder
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _modules() -> dict[str, Path]:
    out = {}
    for pkg in PACKAGES:
        for f in sorted((SRC / pkg / pkg).rglob("*.py")):
            out[_module_name(f)] = f
    return out


MODULES = _modules()


def _resolve(name: str) -> str | None:
    """The project module ``name`` is, or is inside (``a.b.C`` -> ``a.b``)."""
    while name:
        if name in MODULES:
            return name
        name = name.rpartition(".")[0]
    return None


@functools.cache
def _imports(mod: str, path: Path):
    """(imported module, imported names, line, inside a function) for each import."""
    tree = ast.parse(path.read_text(), str(path))
    is_pkg = path.name == "__init__.py"
    out = []

    def visit(node, in_func):
        for child in ast.iter_child_nodes(node):
            inner = in_func or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, ast.Import):
                for a in child.names:
                    out.append((a.name, [], child.lineno, in_func))
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    here = mod.split(".") if is_pkg else mod.split(".")[:-1]
                    here = here[: len(here) - (child.level - 1)]
                    base = ".".join(here + ([base] if base else []))
                names = [a.name for a in child.names]
                out.append((base, names, child.lineno, in_func))
                for n in names:  # "from pkg import module"
                    out.append((f"{base}.{n}", [], child.lineno, in_func))
            visit(child, inner)

    visit(tree, False)
    return out


@functools.cache
def _graph():
    g = {}
    for mod, path in MODULES.items():
        g[mod] = set()
        for target, _, _, _ in _imports(mod, path):
            t = _resolve(target)
            if t is not None and t != mod:
                g[mod].add(t)
    return g


def _cycles(g):
    """Strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, comps, counter = {}, {}, [], set(), [], [0]

    def strong(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in g[v]:
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                comps.append(sorted(comp))

    for v in sorted(g):
        if v not in index:
            strong(v)
    return comps


def _is_package_itself(mod: str) -> bool:
    return MODULES[mod].name == "__init__.py"


def test_the_checker_finds_a_loop_and_a_package_list():
    """The checker itself: a two-module loop is found, the packages are read."""
    assert _cycles({"a": {"b"}, "b": {"a"}, "c": {"a"}}) == [["a", "b"]]
    assert {"cnc_interp", "cnc_ros", "cnc_axis_drive", "cnc_analysis", "cnc_bringup"} <= set(PACKAGES)
    assert "cnc_interp.program.geometry" in MODULES


def test_no_import_loop():
    assert _cycles(_graph()) == []


def test_packages_depend_downwards_as_package_xml_declares():
    bad = []
    for mod, deps in _graph().items():
        pkg = mod.split(".")[0]
        for d in deps:
            dp = d.split(".")[0]
            if dp != pkg and dp not in ALLOWED[pkg]:
                bad.append(f"{mod} -> {d}")
    assert bad == []
    for pkg, allowed in ALLOWED.items():
        xml = (SRC / pkg / "package.xml").read_text()
        declared = set(re.findall(r"<exec_depend>(cnc_\w+)</exec_depend>", xml))
        assert allowed <= declared, (pkg, allowed - declared)


def test_cores_import_neither_rclpy_nor_the_ros_vocabulary():
    bad = []
    for mod, path in MODULES.items():
        if NODE_MODULES.match(mod):
            continue
        for target, _, line, _ in _imports(mod, path):
            root = target.split(".")[0]
            if BAG_ADAPTERS.match(mod) and _resolve(target) in PURE_ROS_VOCABULARY:
                continue
            if root in ("rclpy", "cnc_ros", "launch", "launch_ros") or root.endswith("_msgs"):
                bad.append(f"{path.relative_to(ROOT)}:{line} imports {target}")
    assert bad == []


def test_the_pure_ros_vocabulary_imports_no_rclpy():
    """The contract and the CDR encoders, which the bag adapters use, load without
    rclpy (rclpy only inside the functions that make QoS profiles)."""
    for mod in PURE_ROS_VOCABULARY[1:]:
        for target, _, line, in_func in _imports(mod, MODULES[mod]):
            assert not (target.split(".")[0] == "rclpy" and not in_func), f"{mod}:{line} imports {target}"


def _layer(mod: str) -> int | None:
    parts = mod.split(".")
    layers = LAYERS.get(parts[0])
    if layers is None or len(parts) < 2:
        return None
    for i, names in enumerate(layers):
        if parts[1] in names:
            return i
    return None


def test_sub_packages_are_layered():
    bad = []
    for mod, deps in _graph().items():
        lm = _layer(mod)
        if lm is None:
            continue
        for d in deps:
            ld = _layer(d)
            if d.split(".")[0] == mod.split(".")[0] and ld is not None and ld > lm:
                bad.append(f"{mod} (layer {lm}) -> {d} (layer {ld})")
    assert bad == []


def test_every_layer_names_existing_modules():
    for pkg, layers in LAYERS.items():
        for names in layers:
            for n in names:
                assert f"{pkg}.{n}" in MODULES, f"{pkg}.{n} is in LAYERS but not in src/"
    # every sub-package or top-level module of a layered package has a layer
    for mod in MODULES:
        parts = mod.split(".")
        if parts[0] in LAYERS and len(parts) >= 2:
            assert _layer(mod) is not None, f"{mod} has no layer in LAYERS (docs/architecture.md)"


def test_imports_inside_functions_say_why():
    """An import inside a function has a comment on its line, on the line
    before it, or in the first line of its block's comment."""
    bad = []
    for mod, path in MODULES.items():
        lines = path.read_text().splitlines()
        seen = set()
        for _target, _, line, in_func in _imports(mod, path):
            if not in_func or line in seen:
                continue
            seen.add(line)
            here, before = lines[line - 1], lines[line - 2] if line >= 2 else ""
            if "#" not in here and not before.strip().startswith("#"):
                bad.append(f"{path.relative_to(ROOT)}:{line}: {here.strip()}")
    assert bad == [], "\n".join(bad)


def test_every_project_import_names_a_module_that_exists():
    """An import of this project's packages that names no module (left behind
    by a move) would fail only when its line runs."""
    bad = []
    for mod, path in MODULES.items():
        for target, names, line, _ in _imports(mod, path):
            if target.split(".")[0] not in PACKAGES:
                continue
            if target in MODULES or (names and target in MODULES):
                continue
            if _resolve(target) is not None and target.rpartition(".")[0] in MODULES:
                continue  # "from pkg import name" also adds pkg.name, which is a name, not a module
            bad.append(f"{path.relative_to(ROOT)}:{line} imports {target}")
    assert bad == [], "\n".join(bad)


def test_no_private_names_across_modules():
    bad = []
    for mod, path in MODULES.items():
        for target, names, line, _ in _imports(mod, path):
            t = _resolve(target)
            if t is None or t == mod:
                continue
            for n in names:
                if n.startswith("_") and not n.startswith("__") and f"{t}.{n}" not in MODULES:
                    bad.append(f"{path.relative_to(ROOT)}:{line} imports {n} from {t}")
    assert bad == []


def test_mypy_checks_every_package():
    """``make lint``'s mypy reads ``files`` and ``mypy_path`` of pyproject.toml:
    a package missing there is not checked, and its imports elsewhere count as
    untyped (cnc_base was missing so)."""
    import tomllib

    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["mypy"]
    assert sorted(cfg["files"]) == sorted(f"src/{p}/{p}" for p in PACKAGES)
    assert sorted(cfg["mypy_path"]) == sorted(f"src/{p}" for p in PACKAGES)

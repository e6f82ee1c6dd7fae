"""The package's layering, read from the source with ast (nothing is imported).

A module may import its own package (sideways) or a lower layer, never a higher one; the
modules of layer 0 (the root package's own modules) may import each other. Imports of the
package are at module top: deferring one into a function to dodge a cycle hides the cycle
instead of removing it. Only the command layer (commands/, cli.py) loads its implementations
lazily, by design, so that `graspdiagram --help` starts fast.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "graspdiagram"

# Bottom to top; a unit is a top-level module or subpackage of graspdiagram. Within the
# issue's five layers, learning sits on data (it reads data's datasets) and bench on
# single_demo (it benchmarks it), so each gets its own rank.
LAYERS = [
    {"graspdiagram", "errors", "atomic", "paths", "values", "geometry", "inbox", "offload", "child_process"},  # graspdiagram: __init__.py
    {"scaleout"},  # jobs in-process or on Ray: every layer above may map its jobs
    {"scenario", "store", "data", "language"},
    {"learning"},
    {"station", "perception"},
    {"registration", "control", "simulated", "hwsim", "drivers"},
    {"single_demo", "imitation"},
    {"harness"},  # what drives and judges a run: worlds, sessions, runners, demos
    {"bench", "drawing"},
    {"commands", "cli"},
]
RANK = {unit: rank for rank, units in enumerate(LAYERS) for unit in units}
LAZY_UNITS = {"commands", "cli"}  # may defer package imports (start-up speed)


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        yield path, ".".join(parts)


def _unit(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def _targets(node: ast.Import | ast.ImportFrom, module: str, is_package: bool) -> list[str]:
    """The graspdiagram modules an import statement names (submodules for `from pkg import x`)."""
    if isinstance(node, ast.Import):
        return [a.name for a in node.names if a.name.split(".")[0] == "graspdiagram"]
    base = node.module or ""
    if node.level:
        anchor = module.split(".") if is_package else module.split(".")[:-1]
        anchor = anchor[: len(anchor) - node.level + 1]
        base = ".".join(anchor + ([node.module] if node.module else []))
    if base.split(".")[0] != "graspdiagram":
        return []
    out = []
    for alias in node.names:
        sub = PACKAGE.parent.joinpath(*f"{base}.{alias.name}".split("."))
        target = f"{base}.{alias.name}" if sub.with_suffix(".py").is_file() or sub.is_dir() else base
        if target not in out:
            out.append(target)
    return out


def _imports(tree: ast.Module):
    """(import node, inside a function?) for every import in the module."""
    def walk(node, in_function):
        for child in ast.iter_child_nodes(node):
            nested = in_function or isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                yield child, in_function
            yield from walk(child, nested)

    yield from walk(tree, False)


def _violations():
    upward, deferred, unknown = [], [], []
    for path, module in _modules():
        tree = ast.parse(path.read_text(), str(path))
        src_unit = _unit(module)
        for node, in_function in _imports(tree):
            for target in _targets(node, module, path.name == "__init__.py"):
                dst_unit = _unit(target)
                where = f"{path.relative_to(PACKAGE.parent)}:{node.lineno}"
                if src_unit not in RANK or dst_unit not in RANK:
                    unknown.append(f"{where}: {src_unit} or {dst_unit} has no layer in LAYERS")
                    continue
                lo, hi = RANK[dst_unit], RANK[src_unit]
                if dst_unit != src_unit and lo >= hi and not (lo == hi == 0):
                    upward.append((where, module, target))
                if in_function and src_unit not in LAZY_UNITS:
                    deferred.append((where, module, target))
    return upward, deferred, unknown


def test_every_unit_has_a_layer():
    _, _, unknown = _violations()
    assert not unknown, "\n".join(unknown)


def test_no_import_reaches_a_higher_layer_or_a_sibling_package():
    upward, _, _ = _violations()
    bad = [f"{w}: {m} imports {t}" for w, m, t in upward]
    assert not bad, "imports against the layering (move the shared thing down a layer):\n" + "\n".join(bad)


# What runs on the robot, and the harness that drives and judges it (the simulated person, hwsim
# the arm's stand-in, the worlds and runners): the robot's methods never import the harness.
ROBOT_METHODS = {"imitation", "single_demo"}
HARNESS = {"simulated", "hwsim", "harness"}


def test_the_robot_s_methods_import_no_harness():
    bad = []
    for path, module in _modules():
        if _unit(module) not in ROBOT_METHODS:
            continue
        for node, _ in _imports(ast.parse(path.read_text(), str(path))):
            for target in _targets(node, module, path.name == "__init__.py"):
                if _unit(target) in HARNESS:
                    bad.append(f"{path.relative_to(PACKAGE.parent)}:{node.lineno}: {module} imports {target}")
    assert not bad, "the robot's methods import the harness (move it to graspdiagram/harness):\n" + "\n".join(bad)


def test_package_imports_are_at_module_top():
    _, deferred, _ = _violations()
    bad = [f"{w}: {m} imports {t} inside a function" for w, m, t in deferred]
    assert not bad, "package imports deferred into functions (move them to the top):\n" + "\n".join(bad)


@pytest.mark.parametrize("source, expected", [
    ("from graspdiagram.bench.cpcvv import run_bench\n", "upward"),
    ("def f():\n    from graspdiagram.store import ObjectStore\n", "deferred"),
    ("from graspdiagram.values import Segment\n", None),
    ("from graspdiagram import values\n", None),
    ("from graspdiagram import bench\n", "upward"),
    ("from graspdiagram.data import fss\n", None),
])
def test_the_checker_sees_what_it_should(tmp_path, source, expected, monkeypatch):
    """The checks above can fail: a learning/ module importing bench, or deferring an import."""
    pkg = tmp_path / "graspdiagram"
    (pkg / "learning").mkdir(parents=True)
    for unit in ("bench", "store", "perception/hands"):
        (pkg / unit).mkdir(parents=True, exist_ok=True)
        (pkg / unit / "__init__.py").write_text("")
    (pkg / "values.py").write_text("")
    (pkg / "perception" / "hands" / "hand_model.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "learning" / "__init__.py").write_text("")
    (pkg / "learning" / "probe.py").write_text(source)
    monkeypatch.setitem(globals(), "PACKAGE", pkg)
    upward, deferred, unknown = _violations()
    assert not unknown
    found = "upward" if upward else "deferred" if deferred else None
    assert found == expected, (upward, deferred)

"""The package's shape: a cheap public API, layers that only point down, one error root.

The import graph is read from the source (every ``import``, also those inside functions), so
a new module that imports upwards, or rclpy outside ``drill_sim/ros``, fails here.
"""

from __future__ import annotations

import ast
import importlib
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import drill_sim
from drill_sim.errors import DrillSimError

PACKAGE = Path(drill_sim.__file__).resolve().parent

#: Layer of each top-level part of drill_sim; a module may import its own layer and the ones below.
LAYERS: dict[str, int] = {
    "_jit": 0, "_lazy": 0, "config": 0, "errors": 0, "linalg": 0, "machine": 0, "outputs": 0, "shutdown": 0, "tables": 0, "units": 0,
    "physics": 1,
    "stepping": 2,
    "controllers": 3, "io": 3,
    "analysis": 4,  # reads bags through io
    "cil": 5, "playback": 5, "sweep": 5,  # sweeps run many simulator cases and score them
    "study": 5,  # studies run their sweeps on the sweep engine and score them against a paper
    "bench": 6, "cli": 6, "ros": 6, "testing": 6, "__main__": 6, "__init__": 6,
}
#: Distributions that are ROS 2 itself (rclpy and the message packages it generates code for).
#: Known upward imports, each to be removed by the change it names (then this test fails until the entry goes).
KNOWN_UPWARD: set[str] = set()
ROS_MODULES = {"rclpy", "rcl_interfaces", "std_msgs", "std_srvs", "geometry_msgs", "diagnostic_msgs",
               "rosgraph_msgs", "builtin_interfaces", "drill_sim_msgs"}


def _modules() -> list[tuple[str, Path]]:
    found = []
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        found.append((".".join(("drill_sim", *parts)).removesuffix(".__init__"), path))
    return found


def _imports(module: str, path: Path) -> list[str]:
    """Absolute names of everything ``module`` imports (relative imports resolved)."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parent = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{parent}.{base}" if base else parent
            names.append(base)
    return names


def _part(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_layers_only_point_down() -> None:
    upward = []
    for module, path in _modules():
        own = LAYERS[_part(module)]
        for name in _imports(module, path):
            if name.startswith("drill_sim.") and LAYERS[_part(name)] > own:
                upward.append(f"{module} imports {name}")
    assert set(upward) == KNOWN_UPWARD


def test_only_the_ros_package_imports_ros() -> None:
    outside = [f"{module} imports {name}" for module, path in _modules() if _part(module) != "ros"
               for name in _imports(module, path) if name.split(".")[0] in ROS_MODULES]
    assert outside == []


def test_import_drill_sim_is_cheap_and_the_public_names_resolve() -> None:
    code = ("import sys, drill_sim; heavy = {'numba', 'scipy', 'rclpy', 'pydantic', 'rosbags', 'mcap'}; "
            "print(sorted(heavy & set(sys.modules)))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert loaded.strip() == "[]"
    for name in drill_sim.__all__:
        assert getattr(drill_sim, name) is not None, name
    assert drill_sim.load_config().output.rate == 100.0
    assert set(drill_sim.__all__) <= set(dir(drill_sim))
    with pytest.raises(AttributeError, match="has no attribute 'Simulatr'"):
        drill_sim.Simulatr  # noqa: B018


@pytest.mark.parametrize("package", sorted({module for module, path in _modules() if path.name == "__init__.py"}))
def test_every_package_exports_a_sorted_all_that_resolves(package: str) -> None:
    if package.startswith("drill_sim.ros"):
        pytest.importorskip("drill_sim_msgs")
    mod = importlib.import_module(package)
    exported = mod.__all__
    assert exported == sorted(exported, key=lambda n: (not n.isupper(), not n[:1].isupper(), n)), package
    if hasattr(mod, "__getattr__"):  # lazy: a submodule imported first would shadow an export of its name
        assert not set(exported) & {info.name for info in pkgutil.iter_modules(mod.__path__)}
    for name in exported:
        assert hasattr(mod, name), f"{package}.{name}"


def test_every_error_drill_sim_defines_is_a_drill_sim_error() -> None:
    classes = []
    for module, path in _modules():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef) and any(
                    (base.id if isinstance(base, ast.Name) else getattr(base, "attr", "")).endswith(("Error", "Exception"))
                    for base in node.bases):
                classes.append((module, node.name))
    assert len(classes) >= 10
    for module, name in classes:
        if module.startswith("drill_sim.ros"):
            pytest.importorskip("drill_sim_msgs")
        assert issubclass(getattr(importlib.import_module(module), name), DrillSimError), f"{module}.{name}"

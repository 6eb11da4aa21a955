"""Two layers: core modules never import rclpy; only *_node.py (and ros/ adapters) may.

The rule (docs/architecture.md): in the Python packages, a module is part of the ROS
layer when its file is named *_node.py or it lies in a subpackage named ``ros``;
every other module is core and must import neither rclpy nor a ROS-layer module,
directly or through anything it imports.
"""

from __future__ import annotations

import ast
import pathlib
import sys
import textwrap

import pytest
from testing_helpers import PYTHON_PACKAGES, REPO, run

ROS_MODULE_ROOTS = ("rclpy",)


def is_ros_layer(path: pathlib.Path) -> bool:
    return path.name.endswith("_node.py") or "ros" in path.parent.parts[-1:]


def ros_imports(source: str, filename: str = "<source>") -> list[str]:
    """Every import of rclpy (or of a *_node module) in the source, as 'line: text'."""
    found = []
    tree = ast.parse(source, filename=filename)
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            names = [base] + [f"{base}.{alias.name}" for alias in node.names]
        elif isinstance(node, ast.Call):
            func = node.func
            func_name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if func_name in ("import_module", "__import__") and node.args and isinstance(node.args[0], ast.Constant):
                names = [str(node.args[0].value)]
        for name in names:
            parts = name.split(".")
            if parts[0] in ROS_MODULE_ROOTS or any(p.endswith("_node") or p == "ros" for p in parts[1:]):
                found.append(f"{node.lineno}: {name}")
                break
    return found


def core_modules() -> list[pathlib.Path]:
    modules = []
    for package in PYTHON_PACKAGES:
        for path in sorted((REPO / package / package).rglob("*.py")):
            if not is_ros_layer(path.relative_to(REPO / package)):
                modules.append(path)
    return modules


def test_checker_flags_every_form_of_ros_import():
    bad = textwrap.dedent("""
        import rclpy
        from rclpy.node import Node
        import rclpy.qos as q
        from glider_dmpc import controller_node
        from glider_dmpc.controller_node import main
        import importlib
        importlib.import_module("rclpy.executors")
        __import__("rclpy")
        from glider_dmpc.ros import qos
    """)
    assert len(ros_imports(bad)) == 8
    good = "import numpy\nfrom glider_dmpc import mpc\nimport rclpy_like_name\n"
    assert ros_imports(good) == []


def test_layer_rule_on_paths():
    assert is_ros_layer(pathlib.Path("glider_dmpc/controller_node.py"))
    assert is_ros_layer(pathlib.Path("glider_dmpc/ros/qos.py"))
    assert not is_ros_layer(pathlib.Path("glider_dmpc/mpc.py"))
    assert not is_ros_layer(pathlib.Path("glider_dmpc/node_utils.py"))


def test_core_modules_exist():
    # Every package contributes at least its __init__; the guard is not vacuous.
    assert {p.relative_to(REPO).parts[0] for p in core_modules()} == set(PYTHON_PACKAGES)


@pytest.mark.parametrize("path", core_modules(), ids=lambda p: str(p.relative_to(REPO)))
def test_core_module_does_not_import_rclpy(path):
    assert ros_imports(path.read_text(), str(path)) == []


def test_core_modules_import_without_rclpy():
    # Catches a transitive import too: rclpy is made unimportable, then every core module is imported.
    modules = []
    for path in core_modules():
        package_root = path.parents[len(path.relative_to(REPO).parts) - 2]
        rel = path.relative_to(package_root).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules.append(".".join(parts))
    paths = sorted({str(REPO / p) for p in PYTHON_PACKAGES})
    script = textwrap.dedent(f"""
        import importlib, sys
        sys.path[:0] = {paths!r}
        for blocked in ("rclpy",):
            sys.modules[blocked] = None  # any import of it now raises ImportError
        for name in {modules!r}:
            importlib.import_module(name)
        print("imported", len({modules!r}))
    """)
    result = run([sys.executable, "-c", script], timeout_s=120)
    assert result.returncode == 0, result.stderr
    assert f"imported {len(modules)}" in result.stdout

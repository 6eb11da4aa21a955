"""A controller knows only what a glider would: no path from glider_dmpc to the true ocean or plant state.

Oracle: the import graph. Allowed from the simulation packages are only a-priori data
(the paper's printed model, and for the optional 'plant' model source the vehicle
model's linearisation, which a designer has before the mission); never the current
field, the seawater profile, the plant's integrator or its state.
"""

from __future__ import annotations

import ast
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parents[1] / "glider_dmpc"
FORBIDDEN = ("ocean_env.current_field", "ocean_env.current_kernel", "ocean_env.seawater", "ocean_env.scenario",
             "glider_plant.dynamics", "glider_plant.kernel", "glider_plant.scenario_plant")


def imported_modules(path: pathlib.Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{alias.name}" for alias in node.names)
    return names


@pytest.mark.parametrize("path", sorted(PACKAGE.glob("*.py")), ids=lambda p: p.name)
def test_no_controller_module_imports_the_truth(path):
    bad = sorted(name for name in imported_modules(path)
                 if any(name == f or name.startswith(f + ".") for f in FORBIDDEN))
    assert not bad, f"{path.name} imports {bad}"


def test_the_checker_sees_such_imports(tmp_path):
    sample = tmp_path / "sample.py"
    sample.write_text("from ocean_env.current_field import CurrentField\nimport glider_plant.dynamics as d\n")
    assert {"ocean_env.current_field", "glider_plant.dynamics"} <= imported_modules(sample)

"""The layering the package promises: math modules never import Drake's systems framework.

(import-linter checks the layer order and cycles in CI; this checks the one rule it cannot
express for an external package: ``pydrake.systems`` stays out of model/, control/, sensing/.)
"""

import ast
import pathlib

PACKAGE = pathlib.Path(__file__).resolve().parent.parent / "tiltrotor_drake"
MATH_FILES = sorted(p for layer in ("model", "control", "sensing") for p in (PACKAGE / layer).rglob("*.py"))


def _imported_modules(path: pathlib.Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
    return out


def test_math_modules_do_not_import_drake_systems():
    assert len(MATH_FILES) > 10
    bad = {str(path.relative_to(PACKAGE)): sorted(m for m in _imported_modules(path)
                                                  if m == "pydrake.systems" or m.startswith("pydrake.systems."))
           for path in MATH_FILES}
    bad = {k: v for k, v in bad.items() if v}
    assert not bad, f"Drake systems belong in systems/: {bad}"


def _modules_after(code: str) -> set[str]:
    import json
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", f"{code}\nimport json, sys; print(json.dumps(sorted(sys.modules)))"],
                         capture_output=True, text=True, check=True)
    return set(json.loads(out.stdout.splitlines()[-1]))


def test_the_package_imports_its_public_names_on_first_use():
    """``import tiltrotor_drake`` (and so the command line, and the fork server's start) does not import Drake:
    the public names are imported when first used, and each one is the object of its defining module."""
    import importlib

    import tiltrotor_drake

    assert "pydrake" not in {m.split(".")[0] for m in _modules_after("import tiltrotor_drake.cli")}
    assert sorted(tiltrotor_drake.__all__) == sorted(tiltrotor_drake._PUBLIC)
    for name, module in tiltrotor_drake._PUBLIC.items():
        assert getattr(tiltrotor_drake, name) is getattr(importlib.import_module(module), name), name
        assert name in dir(tiltrotor_drake)
    from tiltrotor_drake import TiltrotorPlant  # noqa: F401 — the from-import form too
    try:
        tiltrotor_drake.NotAName  # noqa: B018
    except AttributeError as err:
        assert "NotAName" in str(err)
    else:
        raise AssertionError("an unknown name must raise AttributeError")


def test_a_closed_loop_on_the_el_plant_imports_neither_multibody_nor_meshcat():
    """What a protocol worker (and its fork server) imports stays light: the multibody twin and the Meshcat scene
    (pydrake.multibody, pydrake.geometry) only come with a multibody plant or a Meshcat."""
    loaded = _modules_after("import tiltrotor_drake.experiments.reproduce as r\n"
                            "from tiltrotor_drake.experiments.scenarios import chapter5_scenario\n"
                            "from tiltrotor_drake.experiments.diagram_config import closed_loop_config\n"
                            "from tiltrotor_drake.systems.closed_loop import MakeClosedLoopDiagram\n"
                            "MakeClosedLoopDiagram(closed_loop_config(chapter5_scenario('ni_ssmpc', 0.0, 1.0)))")
    heavy = {"pydrake.multibody", "pydrake.geometry", "tiltrotor_drake.systems.multibody",
             "tiltrotor_drake.systems.meshcat_scene"}
    assert not heavy & loaded, heavy & loaded
    assert "tiltrotor_drake.systems.multibody" in _modules_after(
        "from tiltrotor_drake.experiments.scenarios import chapter5_scenario, scenario_from_dict\n"
        "from tiltrotor_drake.experiments.diagram_config import closed_loop_config\n"
        "from tiltrotor_drake.systems.closed_loop import MakePlant\n"
        "s = chapter5_scenario('lqr', 0.0, 1.0)\n"
        "MakePlant(closed_loop_config(scenario_from_dict(s.to_dict(), ['plant.model=multibody'])).plant)")


def test_the_protocol_plans_its_figures_without_matplotlib():
    """The protocol's main process plans the figures (and writes the report) from the figure groups alone:
    only its workers, which draw, import matplotlib."""
    loaded = _modules_after(
        "import pathlib\n"
        "from tiltrotor_drake.experiments import reproduce as r\n"
        "results = [{'controller': c, 'case': k, 'frame': f'/x/{c}_{k}.parquet'} for c in r.RUNS for k in r.CASES]\n"
        "tasks = r.figure_tasks(pathlib.Path('/x'), results)\n"
        "assert len(tasks) == 23, len(tasks)")
    assert "matplotlib" not in loaded

"""Build hook: copy the scenario YAMLs of diagrams/ into the package (tiltrotor_drake/scenario_files).

diagrams/ stays at the top level of the repository, where users and tests read it; wheels
carry a copy so that ``load_scenario("helix")`` and ``tiltrotor run helix`` work from any
directory. Everything else is in pyproject.toml.
"""

import pathlib
import shutil

from setuptools import setup
from setuptools.command.build_py import build_py


class BuildPyWithScenarios(build_py):
    def run(self):
        super().run()
        source = pathlib.Path(__file__).parent / "diagrams"
        target = pathlib.Path(self.build_lib) / "tiltrotor_drake" / "scenario_files"
        for path in source.rglob("*.yaml"):
            destination = target / path.relative_to(source)
            destination.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, destination)


setup(cmdclass={"build_py": BuildPyWithScenarios})

"""Write chapter5_20s_reference.json: Tables 5 and 6 indices of a 20 s Chapter 5 protocol run, computed
on the *independent* path — the multibody twin (SDF + MultibodyPlant, systems/multibody.py) as the plant
and Clarabel (interior point) for the MPC's QPs — for tests/test_chapter5_regression.py, which runs the
default path (Euler–Lagrange plant of dynamics.py, DAQP active set) and compares.

    PYTHONPATH=. python tests/data/make_chapter5_reference.py

Re-run it only when the protocol itself changes (Table 4, the circle, the controllers' design), and say
why in the commit: the file is the regression reference.
"""

from __future__ import annotations

import json
import pathlib
import subprocess

from tiltrotor_drake.experiments.scenarios import chapter5_scenario
from tiltrotor_drake.experiments.simulate import run_scenario
from tiltrotor_drake.model.params import COORDINATE_NAMES, INPUT_NAMES

DURATION = 20.0
CONTROLLERS = ("lqr", "i_ssmpc", "ni_ssmpc")
CASES = {"nominal": 0.0, "plus30": 0.3, "minus30": -0.3}
KEYS = [f"mse_{c}" for c in COORDINATE_NAMES] + [f"tv_{u}" for u in INPUT_NAMES]
OUT = pathlib.Path(__file__).with_name("chapter5_20s_reference.json")


def indices(controller: str, uncertainty: float, plant: str, solver: str) -> dict[str, float]:
    s = chapter5_scenario(controller, uncertainty, DURATION)
    s.plant.model, s.controller.qp_solver = plant, solver
    r = run_scenario(s.validate())
    if r.status != "ok":
        raise RuntimeError(f"{controller} {uncertainty:+}: {r.status} {r.reason}")
    return {k: r.metrics[k] for k in KEYS}


def main() -> None:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    data = {"duration_s": DURATION, "plant": "multibody", "qp_solver": "clarabel", "generated_at_commit": commit,
            "cases": {}, "agreement_with_default_path": {}}
    for controller in CONTROLLERS:
        for case, k in CASES.items():
            ref = indices(controller, k, "multibody", "clarabel")
            default = indices(controller, k, "euler_lagrange", "daqp")
            worst = max(abs(default[key] - ref[key]) / abs(ref[key]) for key in KEYS)
            data["cases"][f"{controller}/{case}"] = ref
            data["agreement_with_default_path"][f"{controller}/{case}"] = worst
            print(f"{controller:9s} {case:8s} worst relative difference twin+Clarabel vs EL+DAQP: {worst:.1e}", flush=True)
    OUT.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()

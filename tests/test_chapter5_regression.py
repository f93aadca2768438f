"""Chapter 5 protocol, 20 s (circle (5.1–5.2), Table 4 steps up to 20 s, ±30 % plant uncertainty), on the
default path — Euler–Lagrange plant, DAQP — against the Tables 5/6 indices of the same runs computed on an
independent path: the multibody twin as the plant and Clarabel for the QPs (tests/data/chapter5_20s_reference.json,
written by tests/data/make_chapter5_reference.py). Two plants built differently and two QP algorithms agree
to ~1e-6 (1e-4 where an input saturates); a regression in the loop, the controllers or the metrics does not."""

import json
import pathlib

import pytest

from tiltrotor_drake.experiments.scenarios import chapter5_scenario
from tiltrotor_drake.experiments.simulate import run_scenario

REFERENCE = json.loads((pathlib.Path(__file__).parent / "data" / "chapter5_20s_reference.json").read_text())
UNCERTAINTY = {"nominal": 0.0, "plus30": 0.3, "minus30": -0.3}


@pytest.mark.parametrize("key", sorted(REFERENCE["cases"]), ids=lambda k: k.replace("/", "-"))
def test_chapter5_20s_indices_match_the_independent_path(key):
    controller, case = key.split("/")
    scenario = chapter5_scenario(controller, UNCERTAINTY[case], REFERENCE["duration_s"])
    scenario.controller.qp_solver = "daqp"
    results = run_scenario(scenario.validate())
    assert results.status == "ok", results.reason
    # 10× the two paths' worst relative disagreement on this case when the file was written (≥ 1e-5):
    # ~1e-6 from the plants' integration, up to 9e-5 from the QP solvers' tolerances on saturated samples.
    rtol = max(10.0 * REFERENCE["agreement_with_default_path"][key], 1e-5)
    expected = REFERENCE["cases"][key]
    got = {k: results.metrics[k] for k in expected}
    bad = {k: (got[k], v) for k, v in expected.items() if abs(got[k] - v) > rtol * abs(v)}
    assert not bad, f"{key}: (this run, reference) outside rtol {rtol:.0e}: {bad}"

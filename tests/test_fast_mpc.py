"""The controller sample as one numba call (control/fast_mpc.py) against the Python path it replaces.

``MpcController.use_sample_kernel = False`` runs every sample through ``mpc.solve`` and the
numpy memory update; with the kernel, samples whose hard QP is accepted are one call and the
others continue in Python from the kernel's hard-QP result. Both must log the same closed loop.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest

from tiltrotor_drake.experiments.scenarios import chapter5_scenario
from tiltrotor_drake.experiments.simulate import run_scenario
from tiltrotor_drake.systems.mpc_controller import MpcController


def _run(monkeypatch, use_kernel: bool, name: str, **controller):
    monkeypatch.setattr(MpcController, "use_sample_kernel", use_kernel)
    scenario = chapter5_scenario(name, duration=1.2)
    scenario.controller.qp_solver = "daqp"
    for key, value in controller.items():
        setattr(scenario.controller, key, value)
    scenario.initial.load_offset = [0.7, -0.7]  # a swing outside ±30°: the literal box makes the hard QP infeasible
    result = run_scenario(scenario)
    assert result.status == "ok"
    return result.frame


@pytest.mark.parametrize("name", ["ni_ssmpc", "i_ssmpc"])
@pytest.mark.parametrize("relaxation", ["none", "fallback"])
def test_kernel_and_python_path_log_the_same_closed_loop(monkeypatch, name, relaxation):
    logging.disable(logging.WARNING)
    try:
        fused = _run(monkeypatch, True, name, box_relaxation=relaxation)
        python = _run(monkeypatch, False, name, box_relaxation=relaxation)
    finally:
        logging.disable(logging.NOTSET)
    assert len(fused) == len(python) > 50
    levels = fused["fallback_level"].to_numpy()
    if relaxation == "none":  # the failure path ran: levels above 0 on some samples, 0 on others
        assert (levels > 0).any() and (levels == 0).any()
    for column in fused.columns:
        if column == "solve_time_s":
            continue
        np.testing.assert_allclose(fused[column], python[column], rtol=0, atol=1e-9, err_msg=column)


def test_an_uncached_sample_kernel_is_announced_once(monkeypatch, capsys):
    from tiltrotor_drake.control import fast_mpc
    from tiltrotor_drake.model import kernel

    monkeypatch.setattr(fast_mpc, "_announced", False)
    monkeypatch.setattr(kernel, "has_cache_index", lambda dispatcher: False)
    assert fast_mpc.announce_compile() and not fast_mpc.announce_compile()
    assert capsys.readouterr().err.count(fast_mpc.COMPILE_MESSAGE) == 1
    monkeypatch.setattr(fast_mpc, "_announced", False)
    monkeypatch.setattr(kernel, "has_cache_index", lambda dispatcher: True)
    assert not fast_mpc.announce_compile()

"""ReferenceSource (x_sr, u_r, acceleration) and StepDisturbanceSource (Table 4) as Drake systems."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.model.params import TiltrotorParams
from tiltrotor_drake.model.trajectories import Circle
from tiltrotor_drake.systems.disturbances import TABLE_4, DisturbanceStep, StepDisturbanceSource, step_disturbance
from tiltrotor_drake.systems.reference import (
    REFERENCE_ACCELERATION,
    REFERENCE_INPUT,
    REFERENCE_SIZE,
    REFERENCE_STATE,
    ReferenceSource,
    split_reference,
)


def test_layout_covers_the_reference_vector_once():
    covered = np.zeros(REFERENCE_SIZE, int)
    for s in (REFERENCE_STATE, REFERENCE_INPUT, REFERENCE_ACCELERATION):
        covered[s] += 1
    assert REFERENCE_SIZE == 27 and np.all(covered == 1)


def test_reference_source_on_the_circle():
    params = TiltrotorParams()
    eq = hover_equilibrium(params)
    dut = ReferenceSource(Circle(), params, eq)
    context = dut.CreateDefaultContext()
    for t in (0.0, 12.5, 37.0):
        context.SetTime(t)
        ref = dut.GetOutputPort("reference").Eval(context)
        x_r, u_r, a_r = split_reference(ref)
        w = math.pi / 50  # (5.1–5.2)
        np.testing.assert_allclose(x_r[:3], [3 * math.cos(w * t), 3 * math.sin(w * t), 3 - 2 * math.cos(w * t)], atol=1e-12)
        np.testing.assert_allclose(x_r[10:13], [-3 * w * math.sin(w * t), 3 * w * math.cos(w * t), 2 * w * math.sin(w * t)], atol=1e-12)
        np.testing.assert_allclose(a_r, [-3 * w * w * math.cos(w * t), -3 * w * w * math.sin(w * t), 2 * w * w * math.cos(w * t)], atol=1e-12)
        np.testing.assert_allclose(x_r[[3, 4, 6, 7, 8, 9]], [eq.phi, eq.theta, eq.alpha_r, eq.alpha_l, eq.gamma_1, eq.gamma_2])
        assert x_r[5] == 0.0 and np.all(x_r[13:] == 0.0)  # ψ_r = 0, no angular rates (2.60)
        # u_r solves (2.61) in the least-squares sense: B u_r ≈ M q̈_r + C q̇_r + G
        terms = dynamics.model_terms(x_r[:10], x_r[10:], params)
        qdd = np.zeros(10)
        qdd[:3] = a_r
        rhs = terms.M @ qdd + terms.Cqd + np.asarray(params.friction) * x_r[10:] + terms.G
        np.testing.assert_allclose(terms.B.T @ (terms.B @ u_r - rhs), 0.0, atol=1e-9)
        np.testing.assert_array_equal(dut.GetOutputPort("reference_state").Eval(context), x_r)
        np.testing.assert_allclose(dut.GetOutputPort("reference_input").Eval(context), u_r)
        np.testing.assert_array_equal(dut.GetOutputPort("reference_acceleration").Eval(context), a_r)
    context.SetTime(0.0)
    assert split_reference(dut.GetOutputPort("reference").Eval(context))[1] == pytest.approx(eq.u, rel=0.05)


def test_reference_bad_input():
    with pytest.raises(ValueError, match="reference must have 27 entries"):
        split_reference(np.zeros(26))
    with pytest.raises(ValueError, match="trajectory must have evaluate"):
        ReferenceSource(object())


def test_step_disturbances_accumulate_as_table_4():
    dut = StepDisturbanceSource()
    context = dut.CreateDefaultContext()
    context.SetTime(14.9)
    np.testing.assert_array_equal(dut.GetOutputPort("disturbance").Eval(context), np.zeros(10))
    context.SetTime(100.0)
    np.testing.assert_allclose(dut.GetOutputPort("disturbance").Eval(context), [1, 1, 2, 0.2, 0.2, 0.2, 0.1, 0.2, 0.1, 0.1])
    np.testing.assert_allclose(step_disturbance(TABLE_4, 30.0), [1, 1, 0, 0.2, 0, 0, 0, 0, 0, 0])
    with pytest.raises(ValueError, match="coordinate must be one of"):
        DisturbanceStep("w", 1.0, 1.0)
    with pytest.raises(ValueError, match="steps must be DisturbanceStep"):
        StepDisturbanceSource([("x", 1.0, 1.0)])

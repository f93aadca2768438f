"""The MPCs against their fallback LQR on the linear hover model (no constraint binds there).

Reference values come from theory: the fallback's plan is ũ_L = −K·x̃ held over the horizon, and the LQR
gain minimizes the infinite-horizon cost Σ x̃ᵀΣ_ρx̃ + ũᵀΣ_λũ (discrete Lyapunov equation of each closed loop).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.linearization import DiscreteErrorModel, default_weights
from tiltrotor_drake.control.mpc import IncrementalMpcSettings, NonIncrementalMpcSettings, build_design, make_mpc
from tiltrotor_drake.control.mpc.design import TerminalWeight
from tiltrotor_drake.control.prediction import free_response, input_response
from tiltrotor_drake.control.qp_step_kernels import fallback_plan_into

INC, NONINC = ControllerKind.I_SSMPC, ControllerKind.NI_SSMPC


#: Known, measured: with M = 1 the held last move makes the fallback plan z_L = [ũ_L − ũ(k−1)] a ramp
#: ũ(k−1) + (j+1)·(ũ_L − ũ(k−1)) over the horizon, not ũ_L held (the relaxation widens rows to that ramp).
_RAMP = pytest.mark.xfail(strict=True, reason="M = 1 holds the last move: the fallback plan ramps (a known defect)")


@pytest.mark.parametrize("M", [pytest.param(1, marks=_RAMP), 2, 5])
def test_the_i_ssmpc_fallback_plan_predicts_the_lqr_input_held(M):
    """The relaxation widens rows to the prediction of z_L = fallback_plan_into(...): that prediction must be the
    LQR's input ũ_L held over the horizon (the ũ(k−1) block of the 28-state prediction equals ũ_L at every step)."""
    design = build_design(INC, terminal=TerminalWeight.RICCATI)
    N = 5
    rng = np.random.default_rng(M)
    x_error, u_prev = 0.05 * rng.standard_normal(24), 0.3 * rng.standard_normal(4)
    z = np.zeros(4 * M)
    inf = np.full(4, np.inf)
    fallback_plan_into(design.lqr_gain, x_error, u_prev, np.zeros(4), -inf, inf, M, True, z)
    A, B = design.A_basis[0], design.B
    pred = (input_response(A, B, N, M) @ z + free_response(A, np.concatenate([x_error, u_prev]), N)).reshape(N, 28)
    u_lqr = -design.lqr_gain @ x_error
    np.testing.assert_allclose(pred[:, 24:], np.tile(u_lqr, (N, 1)), atol=1e-12)


def _closed_loop(kind, gain, A24, B24):
    """(A_cl, K_u) with ũ(k) = K_u·s(k): s = x̃ (NI, ũ = K·x̃) or s = [x̃; ũ(k−1)] (I, Δũ = K·s)."""
    if kind is NONINC:
        return A24 + B24 @ gain, gain
    Ku = np.hstack([gain[:, :24], np.eye(4) + gain[:, 24:]])
    A = np.zeros((28, 28))
    A[:24, :24] = A24
    A[:24] += B24 @ Ku
    A[24:] = Ku
    return A, Ku


def _cost_and_tv(kind, gain, A24, B24, Q, R, x0, steps=800):
    A, Ku = _closed_loop(kind, gain, A24, B24)
    W = np.zeros_like(A)
    W[:24, :24] = Q
    W += Ku.T @ R @ Ku
    s0 = np.concatenate([x0, np.zeros(A.shape[0] - 24)])
    J = float(s0 @ scipy.linalg.solve_discrete_lyapunov(A.T, W) @ s0)
    s, u = s0, []
    for _ in range(steps):
        u.append(Ku @ s)
        s = A @ s
    return J, float(np.abs(np.diff(np.array(u), axis=0)).sum())


#: Known, measured (docs/envelope.md): the LMI terminal weight of the initial-state objective (3.46) is up to
#: 31x the Riccati cost-to-go along directions x0 does not fix (the input TV doubles), and M = 1 with the held
#: move costs the I-SSMPC its RMSE on steps: J 143.0 (I) and 140.1 (NI) against the LQR's 135.7.
_GAP = pytest.mark.xfail(strict=True, reason="the dissertation's design (LMI L of (3.46), M = 1 / 2) costs 3-5 % "
                                             "more than the LQR and twice its input variation")


@pytest.mark.parametrize("kind", [pytest.param(INC, marks=_GAP), pytest.param(NONINC, marks=_GAP)])
def test_the_unconstrained_mpc_law_is_not_worse_than_its_fallback_lqr(kind):
    """From 0.5 m off the hover point, on the linear hover model, the unconstrained MPC law costs at most 2 % more
    than the LQR on the LQR's own cost (which the LQR minimizes) and its inputs vary at most 1.3× as much."""
    model = DiscreteErrorModel.build()
    w = default_weights()
    A24, B24 = model.model(np.zeros(3))
    design = build_design(kind)
    settings = IncrementalMpcSettings(backend="daqp") if kind is INC else NonIncrementalMpcSettings(backend="daqp")
    mpc = make_mpc(design, settings)
    x0 = np.zeros(24)
    x0[0] = 0.5
    Q, R = w.state_weight(), w.input_weight()
    J_lqr, tv_lqr = _cost_and_tv(NONINC, -design.lqr_gain, A24, B24, Q, R, x0)
    J_mpc, tv_mpc = _cost_and_tv(kind, mpc.unconstrained_gain(), A24, B24, Q, R, x0)
    assert J_lqr <= J_mpc * (1 + 1e-9)  # the LQR is optimal for its cost: a check of the computation
    assert J_mpc <= 1.02 * J_lqr
    assert tv_mpc <= 1.3 * tv_lqr

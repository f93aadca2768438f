"""The linear error model (2.62–2.65, 4.1): AutoDiff Jacobians, affine basis, augmentation, weights.

Checks are against independent computations (central differences of the float plant,
Drake's ``Linearize`` of the system, ``expm``, a nonlinear simulation) and against the
dissertation's own Appendix A.1, never against numbers produced by this code.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
from pydrake.systems.analysis import Simulator
from pydrake.systems.primitives import Linearize

from tiltrotor_drake.control.linearization import (
    NX_AUGMENTED,
    NX_INCREMENTAL,
    SAMPLE_TIME,
    AffineErrorModel,
    DiscreteErrorModel,
    Discretization,
    ModelKind,
    Weights,
    augment_integral,
    box_vertices,
    default_weights,
    discretize,
    linearize,
    online_error_model,
    output_matrix,
    validate_acceleration_box,
)
from tiltrotor_drake.model.equilibrium import TABLE_2, hover_equilibrium, reference_input, reference_state
from tiltrotor_drake.model.params import STATE_NAMES, TiltrotorParams
from tiltrotor_drake.model.trajectories import Helix, TrajectorySample
from tiltrotor_drake.systems.plant import TiltrotorPlant


@pytest.fixture(scope="module")
def params() -> TiltrotorParams:
    return TiltrotorParams()


@pytest.fixture(scope="module")
def eq(params):
    return hover_equilibrium(params)


@pytest.fixture(scope="module")
def affine(params, eq) -> AffineErrorModel:
    return AffineErrorModel.build(params, equilibrium=eq)


def _sample(acc, vel=(0.0, 0.0, 0.0), pos=(0.0, 0.0, 1.0), yaw=0.0) -> TrajectorySample:
    return TrajectorySample(np.array(pos, float), np.array(vel, float), np.array(acc, float), yaw)


def _float_derivative(plant, context, x, u):
    plant.SetState(context, x)
    plant.get_input_port(0).FixValue(context, u)
    return plant.EvalTimeDerivatives(context).CopyToVector()


# ----------------------------------------------------------------------------- Jacobians
def test_affine_basis_matches_direct_autodiff_at_random_accelerations(params, eq, affine):
    rng = np.random.default_rng(4)
    for _ in range(20):
        a = rng.uniform(-0.5, 0.5, 3)
        vel = rng.uniform(-1.0, 1.0, 3)  # the reference velocity does not enter A (Galilean invariance)
        A_direct, B_direct = online_error_model(_sample(a, vel, pos=rng.uniform(-3, 3, 3)), params, eq)
        np.testing.assert_allclose(affine.A(a), A_direct, rtol=0, atol=1e-9)
        np.testing.assert_allclose(affine.B, B_direct, rtol=0, atol=1e-9)


def test_A_is_not_affine_along_a_yaw_varying_reference(params, eq, affine):
    # The basis is for constant reference angles; a yaw-varying reference needs on-line linearization.
    sample = Helix(face_velocity=True).evaluate(3.0)
    A_online, _ = online_error_model(sample, params, eq)
    assert np.abs(A_online - affine.A(sample.acceleration)).max() > 1e-3
    rotated = AffineErrorModel.build(params, yaw=sample.yaw, equilibrium=eq)
    # with yaw rate ψ̇_r ≠ 0 the Coriolis terms change A as well: still not the constant-yaw basis
    assert np.abs(A_online - rotated.A(sample.acceleration)).max() > 1e-6


@pytest.mark.parametrize("case", ["hover", "generic"])
def test_linearization_matches_central_differences_of_float_plant(params, eq, case):
    rng = np.random.default_rng(11)
    if case == "hover":
        x, u = eq.state((0.0, 0.0, 1.0)), eq.u
    else:
        x = eq.state((0.3, -0.2, 1.5)) + np.concatenate([rng.uniform(-0.2, 0.2, 10), rng.uniform(-0.5, 0.5, 10)])
        u = eq.u + rng.uniform(-1.0, 1.0, 4)
    A, B = linearize(x, u, params)
    plant = TiltrotorPlant(params)
    context = plant.CreateDefaultContext()
    h = 1e-6
    A_fd = np.empty((20, 20))
    for k in range(20):
        e = np.zeros(20)
        e[k] = h
        A_fd[:, k] = (_float_derivative(plant, context, x + e, u) - _float_derivative(plant, context, x - e, u)) / (2 * h)
    B_fd = np.empty((20, 4))
    for k in range(4):
        e = np.zeros(4)
        e[k] = h
        B_fd[:, k] = (_float_derivative(plant, context, x, u + e) - _float_derivative(plant, context, x, u - e)) / (2 * h)
    np.testing.assert_allclose(A, A_fd, rtol=0, atol=1e-6)
    np.testing.assert_allclose(B, B_fd, rtol=0, atol=1e-6)


def test_linearization_matches_drake_linearize_of_the_system(params, eq):
    plant = TiltrotorPlant(params)
    context = plant.CreateDefaultContext()
    x = eq.state((0.0, 0.0, 1.0))
    plant.SetState(context, x)
    plant.get_input_port(0).FixValue(context, eq.u)
    plant.get_input_port(1).FixValue(context, np.zeros(10))
    lin = Linearize(plant, context, input_port_index=plant.get_input_port(0).get_index(),
                    output_port_index=plant.get_output_port(0).get_index(), equilibrium_check_tolerance=1e-6)
    A, B = linearize(x, eq.u, params)
    np.testing.assert_allclose(A, lin.A(), atol=1e-10)
    np.testing.assert_allclose(B, lin.B(), atol=1e-10)


# ----------------------------------------------------------------------------- Appendix A.1
#: Hover columns (the coefficient of "1" in a = [ẍ, ÿ, z̈, 1]) of A₁…A₇, Appendix A.1: column j is
#: ∂q̈/∂(φ, θ, ψ, α_r, α_l, γ₁, γ₂)_j, rows q̈ = (ẍ, ÿ, z̈, φ̈, θ̈, ψ̈, α̈_r, α̈_l, γ̈₁, γ̈₂). Dimensionless per rad → SI as printed.
APPENDIX_A_HOVER = np.array(
    [
        [-0.00059514, -9.8073, 0.0008288, -0.0046833, -0.0094132, 0.076732, 0.016059, 0.0026832, -0.00073044, 0.0082504],
        [9.8082, -0.000072297, 0.15099, 0.0013073, 0.0083691, -0.086587, -0.015877, -0.00078338, -0.001163, -0.0072788],
        [0, 0, 0, 0, 0, 0, 0, 0, 0, 0],
        [10.35, -0.012058, -0.066987, 0.11338, 83.254, 44.695, -79.046, -86.836, -0.089219, -62.589],
        [10.385, 0.015161, -0.066867, -0.16261, 83.618, -44.863, -87.207, -79.386, 0.13242, -62.883],
        [0.00011545, 0.50135, -0.00026876, -1.1232, 0.0018149, -0.021912, -0.003716, 0.00010361, -19.47, -0.0015843],
        [-0.82581, -0.00011472, -0.00066886, 0.0018316, -6.3023, 0.009971, 6.2793, 6.2774, -0.0016341, -14.929],
    ]
).T  # → rows q̈ (10), columns angles (7)

#: Rows q̈ of B in Appendix A.1, per mN and per mN·m (to be multiplied by 1000 for SI).
APPENDIX_B_MILLI = np.array(
    [
        [5.8514e-7, -5.8627e-7, -0.0072859, -0.0072837],
        [0.000372, -0.00037272, -4.309e-6, 1.2962e-7],
        [0.00047596, 0.00047847, -0.000012332, -0.000012345],
        [-0.0052431, 0.0052532, 0.000065861, 4.5665e-7],
        [8.8973e-6, -8.9145e-6, -0.11627, -0.11624],
        [-0.00016133, 0.00016164, 0.0016517, -0.0014272],
        [-0.000022911, 0.000022955, 0.19319, 0.11568],
        [5.2109e-6, -5.221e-6, 0.11568, 0.16148],
        [0.0045003, -0.004509, -0.00005739, -8.4811e-7],
        [-7.7231e-6, 7.738e-6, 0.10172, 0.1017],
    ]
)

_ROWS = ("xdd", "ydd", "zdd", "phidd", "thetadd", "psidd", "alpha_rdd", "alpha_ldd", "gamma_1dd", "gamma_2dd")
_ANGLES = ("phi", "theta", "psi", "alpha_r", "alpha_l", "gamma_1", "gamma_2")
_INPUTS = ("f_r", "f_l", "tau_r", "tau_l")

#: Entries where the appendix disagrees with its own Chapter 2 and Table 2 (docs/dissertation.md lists them).
A_EXCLUDED = {("zdd", "theta"), ("phidd", "alpha_r"), ("phidd", "alpha_l"), ("gamma_1dd", "alpha_l")}
B_EXCLUDED = {("psidd", u) for u in _INPUTS} | {("alpha_rdd", "tau_r")}


def test_hover_jacobian_agrees_with_appendix_a1(affine, capsys):
    ours_A = affine.A0[10:20, 3:10]
    ours_B = affine.B[10:20]
    appendix_B = APPENDIX_B_MILLI * 1000.0  # per mN → per N, per mN·m → per N·m
    lines = [f"{'entry':<24}{'ours':>12}{'appendix':>12}{'ratio':>9}  note"]
    failures = []
    compared = 0
    for ours, ref, cols, excluded in (
        (ours_A, APPENDIX_A_HOVER, _ANGLES, A_EXCLUDED),
        (ours_B, appendix_B, _INPUTS, B_EXCLUDED),
    ):
        for i, row in enumerate(_ROWS):
            for j, col in enumerate(cols):
                if abs(ref[i, j]) <= 0.1:
                    continue
                ratio = ours[i, j] / ref[i, j]
                skip = (row, col) in excluded
                note = "excluded (appendix inconsistent)" if skip else ""
                lines.append(f"d{row}/d{col:<14}{ours[i, j]:12.5g}{ref[i, j]:12.5g}{ratio:9.4f}  {note}")
                if not skip:
                    compared += 1
                    if abs(ratio - 1.0) > 0.02:
                        failures.append(lines[-1])
    assert compared >= 35  # 39 entries above 0.1 outside the exclusions
    assert not failures, "entries off by more than 2 %:\n" + "\n".join(failures)


def test_hover_excluded_entries_are_really_inconsistent_in_the_appendix(affine):
    # The exclusions are not a way to hide errors: each differs from the appendix as docs/dissertation.md says.
    A, B = affine.A0[10:20, 3:10], affine.B[10:20] / 1000.0
    assert abs(A[2, 1]) < 0.02 < APPENDIX_A_HOVER[2, 1]  # ∂z̈/∂θ ≈ 0, appendix 0.151
    for i, j in ((3, 3), (3, 4), (8, 4)):  # sign flips, magnitudes within 40 %
        assert np.sign(A[i, j]) == -np.sign(APPENDIX_A_HOVER[i, j])
        assert 0.6 < abs(A[i, j] / APPENDIX_A_HOVER[i, j]) < 1.6
    assert B[6, 2] == pytest.approx(B[7, 3], rel=0.01)  # B(α̈_r, τ_r) ≈ B(α̈_l, τ_l) by symmetry
    assert B[7, 3] == pytest.approx(APPENDIX_B_MILLI[7, 3], rel=0.02)


def test_acceleration_basis_has_the_structure_of_appendix_a1(affine):
    # A(t) = [0 0 I; 0 Υ(a) A8]: acceleration enters only the angle columns of the q̈ rows.
    for Aj in affine.A_acceleration:
        assert np.abs(Aj[:10]).max() == 0.0
        assert np.abs(Aj[10:, :3]).max() == 0.0
        assert np.abs(Aj[10:, 10:]).max() < 1e-12
    # ∂(∂ÿ/∂φ)/∂z̈ = −1/g·(−g)… Appendix A₁ row ÿ: coefficient of z̈ is −0.99972 ≈ −1 (thrust tilt)
    assert affine.A_acceleration[2][11, 3] == pytest.approx(-0.99972, rel=0.02)
    assert affine.A_acceleration[2][10, 4] == pytest.approx(0.99982, rel=0.02)


# ----------------------------------------------------------------------------- prediction
def _simulate(plant, x0, u, duration):
    context = plant.CreateDefaultContext()
    plant.SetState(context, x0)
    plant.get_input_port(0).FixValue(context, u)
    sim = Simulator(plant, context)
    sim.get_mutable_integrator().set_target_accuracy(1e-10)
    sim.AdvanceTo(duration)
    return context.get_continuous_state_vector().CopyToVector()


@pytest.mark.parametrize("method", list(Discretization))
def test_discrete_error_model_predicts_the_nonlinear_plant(params, eq, method, capsys):
    steps = 42  # 0.504 s
    duration = steps * SAMPLE_TIME
    plant = TiltrotorPlant(params)
    sample = _sample(np.zeros(3))
    x_r, u_r = reference_state(sample, eq), reference_input(sample, eq, params)
    A, B = linearize(x_r, u_r, params)
    A_z, _ = discretize(A, B, SAMPLE_TIME, method)
    nominal = _simulate(plant, x_r, u_r, duration)
    cases = {"all (1 cm, 0.01 rad)": np.r_[np.full(3, 0.01), np.full(7, 0.01), np.zeros(10)]}
    if method is Discretization.ZERO_ORDER_HOLD:  # forward Euler is 6 % off on the fast γ mode alone
        for k, name in enumerate(STATE_NAMES[:10]):
            d = np.zeros(20)
            d[k] = 0.01
            cases[name] = d
    for name, dx in cases.items():
        for sign in (1.0, -1.0):
            deviation = _simulate(plant, x_r + sign * dx, u_r, duration) - nominal
            predicted = np.linalg.matrix_power(A_z, steps) @ (sign * dx)
            rel = np.linalg.norm(predicted - deviation) / np.linalg.norm(deviation)
            assert rel < 0.05, f"{method.value}: perturbation {name} ({sign:+.0f}): |error|/|deviation| = {rel:.4f}"


# ----------------------------------------------------------------------------- augmentation
def test_integral_augmentation_structure():
    rng = np.random.default_rng(0)
    A, B = rng.standard_normal((20, 20)), rng.standard_normal((20, 4))
    Aa, Ba = augment_integral(A, B)
    assert Aa.shape == (NX_AUGMENTED, NX_AUGMENTED) and Ba.shape == (NX_AUGMENTED, 4)
    np.testing.assert_array_equal(Aa[:20, :20], A)
    np.testing.assert_array_equal(Aa[20:, 20:], 0)
    np.testing.assert_array_equal(Ba[20:], 0)
    C = output_matrix()
    x = rng.standard_normal(20)
    np.testing.assert_array_equal(C @ x, x[[0, 1, 2, 5]])  # x, y, z, ψ
    np.testing.assert_array_equal(Aa[20:, :20], C)


def test_discretizations_against_theory():
    rng = np.random.default_rng(1)
    A, B = rng.standard_normal((6, 6)), rng.standard_normal((6, 2))
    Ae, Be = discretize(A, B, 0.01, Discretization.FORWARD_EULER)
    np.testing.assert_allclose(Ae, np.eye(6) + 0.01 * A)
    np.testing.assert_allclose(Be, 0.01 * B)
    Az, Bz = discretize(A, B, 0.01, Discretization.ZERO_ORDER_HOLD)
    np.testing.assert_allclose(Az, scipy.linalg.expm(A * 0.01), atol=1e-14)
    # B_z = ∫₀^t_s e^{Aτ} dτ B, by quadrature
    taus = np.linspace(0, 0.01, 2001)
    integral = np.trapezoid([scipy.linalg.expm(A * t) for t in taus], taus, axis=0)
    np.testing.assert_allclose(Bz, integral @ B, atol=1e-9)


def test_incremental_model_reproduces_the_nonincremental_one(params):
    model = DiscreteErrorModel.build(params)
    a = np.array([0.2, -0.1, 0.3])
    A24, B24 = model.model(a, ModelKind.NONINCREMENTAL)
    A28, B28 = model.model(a, ModelKind.INCREMENTAL)
    assert A28.shape == (NX_INCREMENTAL, NX_INCREMENTAL) and B28.shape == (NX_INCREMENTAL, 4)
    rng = np.random.default_rng(2)
    x, u_prev = rng.standard_normal(24) * 0.01, rng.standard_normal(4)
    xa = np.r_[x, u_prev]
    for _ in range(5):  # ũ(k) = ũ(k−1) + Δu(k)
        du = rng.standard_normal(4) * 0.1
        u = u_prev + du
        x = A24 @ x + B24 @ u
        xa = A28 @ xa + B28 @ du
        u_prev = u
        np.testing.assert_allclose(xa[:24], x, atol=1e-12)
        np.testing.assert_allclose(xa[24:], u, atol=1e-12)


def test_vertices_of_the_acceleration_box(params):
    v = box_vertices()
    assert v.shape == (8, 3)
    assert {tuple(r) for r in v} == {(sx, sy, sz) for sx in (-0.5, 0.5) for sy in (-0.5, 0.5) for sz in (-0.5, 0.5)}
    model = DiscreteErrorModel.build(params)
    A_list, B = model.vertices()
    assert len(A_list) == 8 and B.shape == (24, 4)


# ----------------------------------------------------------------------------- weights and bad input
def test_dissertation_weights_in_si():
    w = default_weights()
    lam = np.diag(w.sigma_lambda)
    # (4.43) with Table 2's thrusts (10288.3 mN, 10268.4 mN) converted to N
    assert lam[0] == pytest.approx(1 / (17 - TABLE_2["f_r"]) ** 2, rel=0.01)
    assert lam[1] == pytest.approx(1 / (17 - TABLE_2["f_l"]) ** 2, rel=0.01)
    assert lam[2:] == pytest.approx([0.25, 0.25])
    rho = np.diag(w.sigma_rho)
    assert rho.shape == (24,)
    pi2 = math.pi**2
    assert rho[:10] == pytest.approx([2, 2, 2, 3 / pi2, 4 / pi2, 5 / pi2, 1 / pi2, 1 / pi2, 5 / pi2, 5 / pi2])
    assert rho[10:20] == pytest.approx([0.25] * 3 + [1 / (9 * pi2)] * 3 + [1 / (100 * pi2)] * 2 + [1 / (9 * pi2)] * 2)
    assert rho[20:] == pytest.approx([6, 6, 6, 150 / pi2])
    assert w.state_weight(ModelKind.INCREMENTAL).shape == (28, 28)


def test_bad_input_raises_value_error():
    w = default_weights()
    bad_rho = np.diag(w.sigma_rho).copy()
    bad_rho[3] = -1.0
    with pytest.raises(ValueError, match="sigma_rho must be positive definite"):
        Weights(bad_rho, np.diag(w.sigma_lambda))
    with pytest.raises(ValueError, match="sigma_lambda must be positive definite"):
        Weights(np.diag(w.sigma_rho), [1.0, 1.0, 0.0, 1.0])
    with pytest.raises(ValueError, match="sigma_rho must be 24 numbers"):
        Weights(np.ones(20), np.ones(4))
    with pytest.raises(ValueError, match="sigma_lambda must be 4 numbers"):
        Weights(np.ones(24), np.eye(3))
    with pytest.raises(ValueError, match="symmetric"):
        Weights(np.ones(24), np.array([[1, 0.1, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]))
    with pytest.raises(ValueError, match=r"lower bound 0.5 > upper bound -0.5 on ydd"):
        validate_acceleration_box([[-0.5, 0.5], [0.5, -0.5], [-0.5, 0.5]])
    with pytest.raises(ValueError, match="acceleration box must have shape"):
        validate_acceleration_box([[-0.5, 0.5]])
    with pytest.raises(ValueError, match="A must have shape"):
        augment_integral(np.eye(19), np.zeros((20, 4)))
    with pytest.raises(ValueError, match="B must have 20 rows"):
        discretize(np.eye(20), np.zeros((19, 4)))
    with pytest.raises(ValueError, match="sample_time must be positive"):
        discretize(np.eye(2), np.zeros((2, 1)), sample_time=0.0)
    with pytest.raises(ValueError, match="x must have shape"):
        linearize(np.zeros(19), np.zeros(4), TiltrotorParams())

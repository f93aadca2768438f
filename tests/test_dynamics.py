"""The Euler–Lagrange model: checked against energy, power balance and independent computations."""

import math

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd, InitializeAutoDiff

from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model.params import TiltrotorParams


def random_state(rng, angle=0.5, rate=3.0):
    q = np.concatenate([rng.uniform(-2, 2, 3), rng.uniform(-angle, angle, 7)])
    qd = np.concatenate([rng.uniform(-rate, rate, 3), rng.uniform(-rate, rate, 7)])
    return q, qd


def jacobian_mass_matrix(q, params):
    p = params.as_vector()
    return np.array(dynamics.mass_matrix_from_jacobians(dynamics.body_jacobians(q, p, dynamics.FLOAT_TRIG), p), dtype=float)


def test_mass_matrix_spd_and_equal_to_jacobian_form(params, rng):
    for _ in range(100):
        q, qd = random_state(rng)
        M = dynamics.model_terms(q, qd, params).M
        np.testing.assert_allclose(M, M.T, atol=1e-15)
        assert np.linalg.eigvalsh(M).min() > 0.0
        np.testing.assert_allclose(M, jacobian_mass_matrix(q, params), rtol=1e-12, atol=1e-14)


def test_mass_matrix_translational_block_is_total_mass(params, rng):
    q, _ = random_state(rng)
    M = dynamics.mass_matrix(q, params)
    np.testing.assert_allclose(M[:3, :3], params.total_mass * np.eye(3), atol=1e-14)


def test_coriolis_equals_christoffel_of_independent_mass_matrix(params, rng):
    """C(q,q̇)q̇ from the generated code vs (2.36) with ∂M/∂q by finite differences."""
    for _ in range(5):
        q, qd = random_state(rng)
        h = 1e-6
        dM = np.empty((10, 10, 10))
        for k in range(10):
            e = np.zeros(10)
            e[k] = h
            dM[k] = (jacobian_mass_matrix(q + e, params) - jacobian_mass_matrix(q - e, params)) / (2 * h)
        # c_kj = ½ Σ_i (∂m_kj/∂q_i + ∂m_ki/∂q_j − ∂m_ij/∂q_k) q̇_i
        christoffel = np.einsum("ikj,i,j->k", dM, qd, qd) - 0.5 * np.einsum("kij,i,j->k", dM, qd, qd)
        Cqd = dynamics.model_terms(q, qd, params).Cqd
        np.testing.assert_allclose(Cqd, christoffel, rtol=1e-7, atol=1e-8 * np.abs(Cqd).max())


def test_gravity_is_gradient_of_potential(params, rng):
    q, _ = random_state(rng)
    q_ad = InitializeAutoDiff(q).flatten()
    P = dynamics.potential_energy(q_ad, params.as_vector(), dynamics.trig_for(q_ad[3]))
    np.testing.assert_allclose(dynamics.model_terms(q, np.zeros(10), params).G, P.derivatives(), rtol=1e-12, atol=1e-14)


def test_input_matrix_matches_virtual_work_of_thrust(params, rng):
    """B's thrust columns = J_v(rotor)ᵀ·(thrust in I) + drag torque through the body rotation."""
    p = TiltrotorParams(drag_ratio=0.01)
    q, _ = random_state(rng)
    jac = dynamics.body_jacobians(q, p.as_vector(), dynamics.FLOAT_TRIG)
    B = dynamics.model_terms(q, np.zeros(10), p).B
    for col, body in ((0, 1), (1, 2)):
        R_CI = np.array(jac.rotation[body], dtype=float)
        thrust_I = R_CI[:, 2]
        Jv = np.array(jac.linear[body], dtype=float)
        sign = 1.0 if body == 1 else -1.0
        # drag torque sign·(k_τ/b)·thrust direction, applied to the main body (angular Jacobian of body 1, in B)
        Jw_body = np.array(jac.angular[0], dtype=float)
        R_BI = np.array(jac.rotation[0], dtype=float)
        drag_B = sign * p.drag_ratio * (R_BI.T @ thrust_I)
        expected = Jv.T @ thrust_I + Jw_body.T @ drag_B
        np.testing.assert_allclose(B[:, col], expected, atol=1e-14)
    np.testing.assert_array_equal(B[:, 2], np.eye(10)[6])
    np.testing.assert_array_equal(B[:, 3], np.eye(10)[7])


def test_power_balance_along_forced_trajectory(params, rng):
    """d/dt(K + P) = q̇ᵀ(B u + F_ext − μ q̇), with dE/dx from AutoDiff of the Jacobian-based energy."""
    from scipy.integrate import solve_ivp

    q, qd = random_state(rng, angle=0.3, rate=1.0)
    u_of_t = lambda t: np.array([10 + 3 * math.sin(3 * t), 10 + 2 * math.cos(2 * t), 0.3 * math.sin(5 * t), -0.2 * math.cos(t)])
    f_of_t = lambda t: 0.2 * np.sin(np.arange(10) + t)
    sol = solve_ivp(lambda t, x: dynamics.state_derivative(x, u_of_t(t), params, f_of_t(t)), (0, 0.5), np.concatenate([q, qd]),
                    rtol=1e-10, atol=1e-10, dense_output=True)
    mu = np.asarray(params.friction)
    for t in np.linspace(0, 0.5, 8):
        x = sol.sol(t)
        u, f = u_of_t(t), f_of_t(t)
        x_ad = InitializeAutoDiff(x).flatten()
        dE_dx = dynamics.total_energy(x_ad, params).derivatives()
        xdot = dynamics.state_derivative(x, u, params, f)
        B = dynamics.model_terms(x[:10], x[10:], params).B
        power = x[10:] @ (B @ u + f - mu * x[10:])
        assert abs(dE_dx @ xdot - power) <= 1e-8 * max(1.0, abs(power))


def test_energy_conserved_without_friction_and_inputs(rng):
    """μ = 0, u = 0, F_ext = 0: K + P drifts < 1e-8 (relative) over 2 s, simulated by the Drake plant."""
    from pydrake.systems.analysis import Simulator

    from tiltrotor_drake.systems.plant import TiltrotorPlant

    p = TiltrotorParams(friction=(0.0,) * 10)
    dut = TiltrotorPlant(p)
    q, qd = random_state(rng, angle=0.5, rate=3.0)
    q[2] = 1.0
    x0 = np.concatenate([q, qd])
    sim = Simulator(dut)
    ctx = sim.get_mutable_context()
    dut.get_input_port(0).FixValue(ctx, np.zeros(4))
    ctx.SetContinuousState(x0)
    integrator = sim.get_mutable_integrator()
    integrator.set_target_accuracy(1e-13)
    integrator.set_maximum_step_size(1e-3)
    E0 = dynamics.total_energy(x0, p)
    sim.AdvanceTo(2.0)
    E1 = dynamics.total_energy(ctx.get_continuous_state_vector().CopyToVector(), p)
    assert abs(E1 - E0) / abs(E0) < 1e-8
    # and the motion was violent enough for the test to mean something
    assert dynamics.kinetic_energy(q, qd, p) > 1.0


def test_autodiff_path_equals_float_path(params, rng):
    from tiltrotor_drake.model import _generated_model_float
    q, qd = random_state(rng)
    x = np.concatenate([q, qd])
    u = rng.uniform(0, 15, 4)
    f = rng.normal(size=10)
    fast = _generated_model_float.state_derivative(x, u, f, params.as_vector(), np.asarray(params.friction))
    x_ad = np.array([AutoDiffXd(v, np.zeros(1)) for v in x])
    generic = np.array([v.value() for v in dynamics.state_derivative(x_ad, u, params, f)])
    np.testing.assert_allclose(fast, generic, rtol=1e-12, atol=1e-12)


@pytest.mark.slow
def test_generated_code_is_up_to_date():
    """The committed generated files equal a fresh derivation from dynamics.py."""
    from tiltrotor_drake.model import codegen
    generic, fast = codegen.generate_sources()
    assert codegen.GENERATED_PATH.read_text() == generic
    assert codegen.GENERATED_FLOAT_PATH.read_text() == fast

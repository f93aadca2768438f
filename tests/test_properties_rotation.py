"""Property-based tests of the invariance to a rotation about the world z axis.

The equations of motion (2.55) do not single out a heading: rotating positions, velocities and the
x, y generalized forces by R_z(a) and adding a to ψ maps solutions onto solutions. The controllers
work in the reference's heading frame, so the input they compute must not change when the state,
the reference (and the world-frame parts of their memory) are rotated together — for any yaw, any
state and, for the MPCs, whatever constraints are active, as long as the world-frame arena is not
(positions here stay within 2.5 m of its centre, the arena is ±4 m)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tiltrotor_drake.control import heading
from tiltrotor_drake.control.kinds import ControllerKind
from tiltrotor_drake.control.lqr import LqrController
from tiltrotor_drake.control.mpc import IncrementalMpcSettings, NonIncrementalMpcSettings, build_design, make_mpc
from tiltrotor_drake.control.qp import QpBackend
from tiltrotor_drake.control.sampled import SampledMpc
from tiltrotor_drake.model.equilibrium import hover_equilibrium
from tiltrotor_drake.systems.controllers import LqrControllerSystem
from tiltrotor_drake.systems.mpc_controller import extrapolate_reference
from tiltrotor_drake.systems.plant import TiltrotorPlant

PROPERTY = settings(max_examples=40, deadline=None, derandomize=True, database=None)

yaws = st.floats(min_value=-4 * math.pi, max_value=4 * math.pi, allow_nan=False)


def _vector(n: int, bound: float):
    return st.lists(st.floats(min_value=-bound, max_value=bound), min_size=n, max_size=n).map(np.array)


def rotate_state(x: np.ndarray, a: float) -> np.ndarray:
    """The 20-state rotated about world z by a: R_z(a) on x, y and ẋ, ẏ; ψ + a."""
    out = heading.to_heading_frame(x, -a)
    out[5] += a
    return out


def rotate_governor(g: np.ndarray, a: float) -> np.ndarray:
    """A governor offset (world frame: position 3, velocity 3, ψ, ψ̇) rotated about world z by a."""
    out = np.array(g, dtype=float)
    out[0:3] = heading.rotate_xy(g[0:3], a)
    out[3:6] = heading.rotate_xy(g[3:6], a)
    return out


# ----------------------------------------------------------------------------- the plant
@pytest.fixture(scope="module")
def plant_and_context():
    plant = TiltrotorPlant()
    return plant, plant.CreateDefaultContext(), plant.AllocateTimeDerivatives()


def _derivative(plant_and_context, x, u, f_ext):
    plant, context, derivatives = plant_and_context
    plant.get_control_input_port().FixValue(context, u)
    plant.get_disturbance_input_port().FixValue(context, f_ext)
    plant.SetState(context, x)
    plant.CalcTimeDerivatives(context, derivatives)
    return derivatives.CopyToVector()


plant_states = st.tuples(_vector(3, 5.0), _vector(2, 0.5), st.floats(-10.0, 10.0), _vector(4, 0.5),
                         _vector(10, 2.0)).map(lambda p: np.concatenate([p[0], p[1], [p[2]], p[3], p[4]]))
inputs = st.tuples(_vector(2, 1.0), _vector(2, 1.0)).map(lambda p: np.concatenate([9.0 + 8.0 * p[0], 2.0 * p[1]]))


@PROPERTY
@given(plant_states, inputs, _vector(10, 2.0), yaws)
def test_plant_derivative_commutes_with_a_rotation_about_world_z(plant_and_context, x, u, f_ext, a):
    """f(R·x, u, R·F) = R·f(x, u, F) on the Drake plant (the numba kernel a simulation integrates)."""
    f_rot = f_ext.copy()
    f_rot[0:2] = heading.rotate_xy(f_ext[0:2], a)
    lhs = _derivative(plant_and_context, rotate_state(x, a), u, f_rot)
    rhs = heading.to_heading_frame(_derivative(plant_and_context, x, u, f_ext), -a)  # R on ṗ and p̈; ψ̇ unchanged
    np.testing.assert_allclose(lhs, rhs, rtol=1e-9, atol=1e-9)


# ----------------------------------------------------------------------------- the controllers
EQ = hover_equilibrium()

#: A reference state near hover: position, ψ_r, velocity and ψ̇_r (the other entries at the equilibrium's).
references = st.tuples(_vector(3, 1.5), st.floats(-10.0, 10.0), _vector(3, 0.5), st.floats(-0.5, 0.5))
#: A state error: position, angles (φ, θ, ψ, α_r, α_l, γ₁, γ₂), velocity, angular rates.
errors = st.tuples(_vector(3, 0.6), _vector(7, 0.15), _vector(3, 0.4), _vector(7, 0.3)).map(np.concatenate)


def _reference_state(r) -> np.ndarray:
    position, psi, velocity, psi_rate = r
    x_r = EQ.state(tuple(position + np.array([0.0, 0.0, 1.5])))
    x_r[5], x_r[10:13], x_r[15] = psi, velocity, psi_rate
    return x_r


class _PythonPathLqr(LqrControllerSystem):
    use_sample_kernel = False  # the numpy path, the sample kernel's reference


@pytest.fixture(scope="module")
def lqr_systems():
    controller = LqrController()
    governor = heading.ReferenceGovernor(position=0.3, velocity=0.5, heading=0.2)
    systems = [cls(controller, governor) for cls in (LqrControllerSystem, _PythonPathLqr)]
    return [(s, s.CreateDefaultContext()) for s in systems]


def _lqr_update(system, context, x, ref, xi, g):
    system.get_state_input_port().FixValue(context, x)
    system.get_reference_input_port().FixValue(context, ref)
    context.SetDiscreteState(0, xi)
    context.SetDiscreteState(2, g)
    new = system.EvalUniquePeriodicDiscreteUpdate(context)
    return new.get_vector(1).CopyToVector(), new.get_vector(0).CopyToVector(), new.get_vector(2).CopyToVector()


@PROPERTY
@given(references, errors, _vector(3, 2.0), _vector(4, 0.5), _vector(8, 0.2), yaws)
def test_lqr_input_is_unchanged_when_state_and_reference_turn_together(lqr_systems, r, e, acc, xi, g, a):
    """u(R·x, R·x_r, R·ξ, R·d) = u(x, x_r, ξ, d); the world-frame ξ(k+1) and governor offset turn with them.
    Both the one-call sample kernel and the numpy path, with a governor whose bounds the errors reach."""
    x_r = _reference_state(r)
    x = x_r + e
    ref = np.concatenate([x_r, EQ.u, acc])
    ref_rot = np.concatenate([rotate_state(x_r, a), EQ.u, heading.rotate_xy(acc, a)])
    xi_rot = heading.integral_to_world(xi, a)  # ξ is world frame: R_z(a) on ∫x̃, ∫ỹ
    for system, context in lqr_systems:
        u, xi_next, g_next = _lqr_update(system, context, x, ref, xi, g)
        u_rot, xi_next_rot, g_next_rot = _lqr_update(system, context, rotate_state(x, a), ref_rot, xi_rot,
                                                     rotate_governor(g, a))
        np.testing.assert_allclose(u_rot, u, rtol=0, atol=1e-9)
        np.testing.assert_allclose(xi_next_rot, heading.integral_to_world(xi_next, a), rtol=0, atol=1e-12)
        np.testing.assert_allclose(g_next_rot, rotate_governor(g_next, a), rtol=0, atol=1e-12)


@pytest.fixture(scope="module")
def mpcs():
    """I-SSMPC and NI-SSMPC on DAQP, each as the one-call kernel and as the Python path."""
    out = []
    for kind, base in ((ControllerKind.I_SSMPC, IncrementalMpcSettings()),
                       (ControllerKind.NI_SSMPC, NonIncrementalMpcSettings())):
        mpc = make_mpc(build_design(kind), base.replace(backend=QpBackend.DAQP))
        governor = heading.ReferenceGovernor(position=0.5, velocity=0.6, heading=0.3)
        out += [SampledMpc(mpc, governor, use_kernel=True), SampledMpc(mpc, governor, use_kernel=False)]
    return out


def _memory(sampled: SampledMpc, xi, u_prev, g) -> np.ndarray:
    lay = sampled.layout
    m = np.zeros(lay.size)
    m[lay.integral], m[lay.u_error], m[lay.governor] = xi, u_prev, g
    return m


@settings(max_examples=25, deadline=None, derandomize=True, database=None)
@given(references, errors, _vector(3, 1.0), _vector(4, 0.2), _vector(4, 0.5), _vector(8, 0.2), yaws)
def test_mpc_input_is_unchanged_when_state_and_reference_turn_together(mpcs, r, e, acc, xi, u_prev, g, a):
    """The I-SSMPC's and NI-SSMPC's u, QP status, fallback level and active set do not depend on the yaw of the
    whole problem (state, reference, horizon, ξ and governor offset rotated together), within solver tolerance;
    the world-frame ξ(k+1) and predicted positions turn with it."""
    x_r = _reference_state(r)
    x = x_r + e
    ref = np.concatenate([x_r, EQ.u, acc])
    ref_rot = np.concatenate([rotate_state(x_r, a), EQ.u, heading.rotate_xy(acc, a)])
    for sampled in mpcs:
        n = sampled.mpc.settings.prediction_horizon
        states = extrapolate_reference(x_r, acc, sampled.mpc.settings.sample_time, n)
        states_rot = np.array([rotate_state(s, a) for s in states])
        out = sampled.sample(x, ref, _memory(sampled, xi, u_prev, g), states, acc.copy())
        u, log = out.u.copy(), out.log.copy()
        memory, positions = out.memory.copy(), out.positions.copy().reshape(-1, 3)
        rot = sampled.sample(rotate_state(x, a), ref_rot,
                             _memory(sampled, heading.integral_to_world(xi, a), u_prev, rotate_governor(g, a)),
                             states_rot, heading.rotate_xy(acc, a))
        np.testing.assert_allclose(rot.u, u, rtol=0, atol=1e-6)
        for field in (2, 4, 5):  # qp_status, qp_active_constraints, fallback_level
            assert rot.log[field] == log[field]
        lay = sampled.layout
        np.testing.assert_allclose(rot.memory[lay.integral], heading.integral_to_world(memory[lay.integral], a),
                                   rtol=0, atol=1e-8)
        np.testing.assert_allclose(rot.memory[lay.governor], rotate_governor(memory[lay.governor], a),
                                   rtol=0, atol=1e-9)
        np.testing.assert_allclose(rot.positions.reshape(-1, 3), heading.rotate_xy(positions, a), rtol=0, atol=1e-6)

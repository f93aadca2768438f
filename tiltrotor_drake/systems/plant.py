"""The Euler–Lagrange model of Chapter 2 as a Drake LeafSystem."""

from __future__ import annotations

import math

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.math import RotationMatrix
from pydrake.systems.framework import BasicVector_, ContinuousStateIndex, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from tiltrotor_drake.model import dynamics
from tiltrotor_drake.model.params import TiltrotorParams

#: Names of the four bodies, in the order of the ``body_poses`` output.
BODY_NAMES: tuple[str, ...] = ("body", "rotor_r", "rotor_l", "load")


class NonFiniteValueError(RuntimeError):
    """A NaN or infinity reached the plant (input, state or derivative)."""


def _describe_nonfinite(name: str, value: np.ndarray, time: float) -> str:
    bad = [i for i, v in enumerate(value) if not math.isfinite(v)]
    return f"TiltrotorPlant: non-finite {name} at t = {time:.6g} s (entries {bad}): {np.array2string(value, precision=4)}"


class _PlantMethods:
    """The ports, state helper, dynamics and poses of :data:`TiltrotorPlant_`, shared by every scalar type
    (the template's class only declares the system)."""

    # ---------------------------------------------------------------- ports
    def get_control_input_port(self):
        return self._control

    def get_disturbance_input_port(self):
        return self._disturbance

    def get_state_output_port(self):
        return self._state

    def get_body_poses_output_port(self):
        return self._poses

    # ---------------------------------------------------------------- state helpers
    def SetState(self, context, x) -> None:
        """Set the continuous state x_s (20, order of (2.53))."""
        x = np.asarray(x)
        if x.shape != (dynamics.NX,):
            raise ValueError(f"state must have {dynamics.NX} entries, got shape {x.shape}")
        context.SetContinuousState(x)

    # ---------------------------------------------------------------- dynamics
    def DoCalcTimeDerivatives(self, context, derivatives):
        x = context.get_continuous_state_vector().CopyToVector()
        u = self._control.Eval(context)
        f_ext = (
            self._disturbance.Eval(context)
            if self._disturbance.HasValue(context)
            else self._zero_disturbance
        )
        if self._is_float:
            xdot = self._float_derivative(context.get_time(), x, u, f_ext)
        else:
            xdot = dynamics.state_derivative(x, u, self.params, f_ext)
        derivatives.SetFromVector(xdot)  # one pybind call (get_mutable_vector() first costs another)

    def _float_derivative(self, time: float, x, u, f_ext) -> np.ndarray:
        """ẋ_s from one numba call that also checks finiteness; raises :class:`NonFiniteValueError` naming
        what is not finite (or the mass matrix that is not positive definite)."""
        xdot = self._xdot
        try:
            code = self._checked(x, u, f_ext, self._p, self._mu, xdot)
            if code == 1:  # a non-finite entry (or only a sum that overflowed)
                self._raise_if_nonfinite(time, x, u, f_ext)
                xdot[:] = self._fast(x, u, f_ext, self._p, self._mu)
                code = 0 if math.isfinite(xdot.sum()) else 2
        except ValueError as err:  # the Cholesky factor met a non-PD matrix
            raise NonFiniteValueError(
                f"TiltrotorPlant: {err} at t = {time:.6g} s, state {x}"
            ) from None
        if code == 3:
            raise NonFiniteValueError(
                f"TiltrotorPlant: mass matrix is not positive definite (non-finite state?) at "
                f"t = {time:.6g} s, state {x}"
            )
        if code == 2:
            raise NonFiniteValueError(
                _describe_nonfinite("state derivative", xdot, time)
            )
        return xdot

    def _raise_if_nonfinite(self, time, x, u, f_ext):
        for name, value in (("state", x), ("control input", u), ("disturbance input", f_ext)):
            if not np.all(np.isfinite(value)):
                raise NonFiniteValueError(_describe_nonfinite(name, value, time))

    def _calc_body_poses(self, context, output: BasicVector_):
        x = context.get_continuous_state_vector().CopyToVector()
        if not self._is_float:
            x = np.array([v.value() if isinstance(v, AutoDiffXd) else float(v.Evaluate()) for v in x])
        out = np.empty(7 * len(BODY_NAMES))
        for i, (R, p) in enumerate(dynamics.body_poses(x[: dynamics.NQ], self.params)):
            quat = RotationMatrix(np.asarray(R, dtype=float)).ToQuaternion()
            out[7 * i : 7 * i + 4] = quat.wxyz()
            out[7 * i + 4 : 7 * i + 7] = np.asarray(p, dtype=float)
        output.SetFromVector(out)


@TemplateSystem.define("TiltrotorPlant_")
def TiltrotorPlant_(T):
    """Scalar-templated tilt-rotor plant; ``TiltrotorPlant = TiltrotorPlant_[float]``."""

    class Impl(_PlantMethods, LeafSystem_[T]):
        """The 10-DOF tilt-rotor with suspended load, (2.55).

        Inputs
        ------
        control : 4
            u = (f_r, f_l, τ_r, τ_l) [N, N, N·m, N·m].
        disturbance : 10
            F_ext, generalized forces [N on x, y, z; N·m on the angles]; zero when
            not connected.

        Outputs
        -------
        state : 20
            x_s = (q, q̇) in the order of (2.53).
        body_poses : 28
            For the main body, right rotor, left rotor and load (``BODY_NAMES``), the
            pose of each centre of mass in the inertial frame as
            (qw, qx, qy, qz, px, py, pz).

        State
        -----
        Continuous, 20 (10 positions, 10 velocities): x_s.

        Parameters
        ----------
        params : TiltrotorParams
            Physical parameters (Table 1); defaults to ``TiltrotorParams()``.

        Notes
        -----
        A non-finite input, state or derivative raises :class:`NonFiniteValueError`
        naming what and when (Drake's error-controlled integrators otherwise spin
        forever on NaN).
        """

        def _construct(self, params: TiltrotorParams | None = None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self.params = params if params is not None else TiltrotorParams()
            if not isinstance(self.params, TiltrotorParams):
                raise ValueError(f"params must be a TiltrotorParams, got {type(self.params).__name__}")
            self._p = self.params.as_vector()
            self._mu = np.array(self.params.friction)
            self._is_float = T is float
            self._zero_disturbance = np.zeros(dynamics.NQ)
            if self._is_float:
                from tiltrotor_drake.model.kernel import float_kernel  # says so when numba compiles it
                kernel = float_kernel()
                self._fast, self._checked = kernel.state_derivative, kernel.checked_state_derivative
                self._xdot = np.empty(dynamics.NX)
            self._control = self.DeclareVectorInputPort(name="control", size=dynamics.NU)
            self._disturbance = self.DeclareVectorInputPort(name="disturbance", size=dynamics.NQ)
            self.DeclareContinuousState(dynamics.NQ, dynamics.NQ, 0)
            self._state = self.DeclareStateOutputPort("state", ContinuousStateIndex(0))
            self._poses = self.DeclareVectorOutputPort(
                name="body_poses", size=7 * len(BODY_NAMES), calc=self._calc_body_poses,
                prerequisites_of_calc={self.q_ticket()},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other.params, converter=converter)

    return Impl


#: The float plant, ``TiltrotorPlant(params)``.
TiltrotorPlant = TiltrotorPlant_[None]

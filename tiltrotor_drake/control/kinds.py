"""The one enum that names a controller: the LQR baseline and the two MPCs of Chapter 3."""

from __future__ import annotations

import enum

from tiltrotor_drake.control.linearization import ModelKind


class ControllerKind(enum.Enum):
    """Which controller closes the loop (the scenario's ``controller.kind``)."""

    LQR = "lqr"  #: the LQR baseline of Section 4.3 on the 24-state error model
    I_SSMPC = "i_ssmpc"  #: I-SSMPC (Sections 3.1, 4.1): decision variables Δũ, 28-state model [x̃; ũ(k−1)]
    NI_SSMPC = "ni_ssmpc"  #: NI-SSMPC (Sections 3.2, 4.2): decision variables ũ, 24-state model

    @property
    def is_mpc(self) -> bool:
        """True for the two MPCs."""
        return self is not ControllerKind.LQR

    @property
    def model_kind(self) -> ModelKind:
        """The error model the controller predicts with (28 states for I-SSMPC, 24 otherwise)."""
        return ModelKind.INCREMENTAL if self is ControllerKind.I_SSMPC else ModelKind.NONINCREMENTAL

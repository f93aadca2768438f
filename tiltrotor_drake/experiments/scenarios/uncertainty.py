"""The ``uncertainty`` block: parametric uncertainty of the simulated plant."""

from dataclasses import dataclass

from tiltrotor_drake.experiments.schema import POSITIVE, rules
from tiltrotor_drake.model.params import TiltrotorParams


@rules(mass_scale=POSITIVE, inertia_scale=POSITIVE, load_mass_scale=POSITIVE, cable_length_scale=POSITIVE)
@dataclass
class UncertaintyConfig:
    """Parametric uncertainty of the *simulated* plant (the controllers keep nominal values).

    Scale factors: ``mass_scale`` on the main body and rotor masses, ``inertia_scale``
    on their inertia tensors, ``load_mass_scale`` on the load's mass and inertia,
    ``cable_length_scale`` on l. Section 5.4 uses 1.3 / 0.7 on the first three.
    """

    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    load_mass_scale: float = 1.0
    cable_length_scale: float = 1.0

    def apply(self, params: TiltrotorParams) -> TiltrotorParams:
        def s(matrix, k):
            return tuple(tuple(k * v for v in row) for row in matrix)

        return params.replace(
            m1=params.m1 * self.mass_scale,
            m2=params.m2 * self.mass_scale,
            m3=params.m3 * self.mass_scale,
            I1=s(params.I1, self.inertia_scale),
            I2=s(params.I2, self.inertia_scale),
            I3=s(params.I3, self.inertia_scale),
            m4=params.m4 * self.load_mass_scale,
            I4=s(params.I4, self.load_mass_scale),
            cable_length=params.cable_length * self.cable_length_scale,
        )


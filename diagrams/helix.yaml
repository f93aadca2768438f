# A climbing helix (1.5 m radius, 30 s per turn, 5 cm/s climb) under the LQR baseline.
name: helix
description: climbing helix (LQR)
duration: 30.0
controller: {kind: lqr}
trajectory:
  helix: {radius: 1.5, period: 30.0, z0: 1.0, climb_rate: 0.05}
initial: {position: [1.5, 0.0, 1.0], at_equilibrium: true}

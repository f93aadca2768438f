# Hover at 1.5 m under NI-SSMPC; a 1.5 N (1 - cos) gust along x for 2 s and a 0.8 N
# gust along y, then a 0.3 N·m yaw gust. Shows disturbance rejection and the load swing.
name: hover_gust
description: hover with wind gusts (NI-SSMPC)
duration: 20.0
controller: {kind: ni_ssmpc}
trajectory:
  hover: {position: [0.0, 0.0, 1.5], yaw: 0.0}
initial: {position: [0.0, 0.0, 1.5], at_equilibrium: true}
disturbances:
  gusts:
    - {dof: x, value: 1.5, start: 3.0, duration: 2.0}
    - {dof: y, value: 0.8, start: 8.0, duration: 1.5}
    - {dof: psi, value: 0.3, start: 13.0, duration: 1.0}

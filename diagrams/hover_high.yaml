# Hover at 6.5 m, above Table 3's 5.5 m ceiling, with the arena raised to 8 m; a 1 N gust along x
# for 2 s. With the default arena the reference itself lies outside the box: see docs/mpc_formulation.md.
name: hover_high
description: hover at 6.5 m with the arena raised to 8 m, 1 N gust (NI-SSMPC)
duration: 10.0
arena: {x: [-4.0, 4.0], y: [-4.0, 4.0], z: [0.0, 8.0]}
controller: {kind: ni_ssmpc}
trajectory:
  hover: {position: [0.0, 0.0, 6.5], yaw: 0.0}
initial: {position: [0.0, 0.0, 6.5], at_equilibrium: true}
disturbances:
  gusts:
    - {dof: x, value: 1.0, start: 2.0, duration: 2.0}

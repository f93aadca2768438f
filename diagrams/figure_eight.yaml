# A figure eight (lemniscate of Gerono, 4 m by 1.5 m, 40 s) at 2 m under I-SSMPC.
name: figure_eight
description: figure-eight trajectory (I-SSMPC)
duration: 40.0
controller: {kind: i_ssmpc}
trajectory:
  lemniscate: {a: 2.0, b: 1.5, period: 40.0, z: 2.0}
initial: {position: [0.0, 0.0, 2.0], at_equilibrium: true}

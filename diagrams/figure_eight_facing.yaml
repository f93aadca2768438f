# A 12 s figure eight (lemniscate of Gerono, 4 m by 1.5 m) at 2 m with the heading along the velocity
# (face_velocity: ψ_r unwrapped through ±π), under I-SSMPC. Peak acceleration ≈ 0.8 m/s².
# The error model is linearized along the full-state reference (trajectory.reference, the default);
# --set controller.terminal_cost_reference=full_state designs the terminal cost along it too
# (position RMSE 11 mm instead of 5 mm: see the design page of the documentation).
name: figure_eight_facing
description: 12 s figure eight facing its velocity (I-SSMPC)
duration: 24.0
controller: {kind: i_ssmpc}
trajectory:
  lemniscate: {a: 2.0, b: 1.5, period: 12.0, z: 2.0, face_velocity: true, yaw_offset: 0.0}
initial: {position: [0.0, 0.0, 2.0], at_equilibrium: true, yaw: 0.6435, velocity: [1.0472, 0.7854, 0.0]}

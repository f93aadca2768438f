# Hover at 1.5 m heading 3 rad, started on that heading by initial.yaw (no initial heading error), LQR.
name: hover_yawed
description: hover heading 3 rad, started with initial.yaw (LQR)
duration: 10.0
controller: {kind: lqr}
trajectory:
  hover: {position: [0.0, 0.0, 1.5], yaw: 3.0}
initial: {position: [0.0, 0.0, 1.5], at_equilibrium: true, yaw: 3.0, yaw_rate: 0.0}

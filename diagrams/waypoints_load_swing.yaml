# Minimum-jerk waypoints with the load released 0.3 rad from vertical (NI-SSMPC).
name: waypoints_load_swing
description: waypoints, load starting with a 0.3 rad swing (NI-SSMPC)
duration: 24.0
controller: {kind: ni_ssmpc}
trajectory:
  waypoints:
    points: [[0.0, 0.0, 1.0], [1.5, 0.0, 1.5], [1.5, 1.5, 1.5], [0.0, 0.0, 1.0]]
    durations: [6.0, 6.0, 8.0]
initial:
  position: [0.0, 0.0, 1.0]
  at_equilibrium: true
  load_offset: [0.3, -0.2]

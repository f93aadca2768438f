# Waypoints flown through without stopping (fly_through: one quintic spline through the points at
# their times, at rest at the first and last only), the heading along the velocity (NI-SSMPC).
name: waypoints_fly_through
description: fly-through waypoints facing their velocity (NI-SSMPC)
duration: 26.0
controller: {kind: ni_ssmpc}
trajectory:
  waypoints:
    points: [[0.0, 0.0, 1.0], [1.5, 0.0, 1.5], [1.5, 1.5, 1.5], [-0.5, 1.0, 1.2], [0.0, 0.0, 1.0]]
    durations: [5.0, 5.0, 6.0, 5.0]
    fly_through: true
    face_velocity: true
initial: {position: [0.0, 0.0, 1.0], at_equilibrium: true, yaw: -0.2323}   # on the reference's held start heading

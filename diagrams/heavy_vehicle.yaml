# A user's vehicle of Table 1's layout: body and rotors 1.5x heavier (masses and inertias), the load
# 2x heavier, motors and servos 1.5x stronger (thrust_max, torque_max: the input weights of (4.43)
# scale with them; the actuators block saturates at the same values). The controllers' model, hover
# equilibrium, weights and terminal cost follow the vehicle. Print it: tiltrotor vehicle diagrams/heavy_vehicle.yaml
# (the inertias keep Table 1's proportions, which fail the triangle inequality: a one-line warning).
name: heavy_vehicle
description: a 1.5x heavier vehicle with a 2x heavier load on the Chapter 5 circle (NI-SSMPC)
duration: 30.0
vehicle:
  m1: 2.320905                                    # kg (Table 1: 1.54727)
  m2: 0.339555
  m3: 0.339555
  m4: 0.176                                       # kg (Table 1: 0.088)
  I1: [0.02609171196, 0.00858940179, 0.041021185695]   # kg·m², principal moments
  I2: [0.000166493475, 0.032967, 0.00126255933]
  I3: [0.000166493475, 0.032967, 0.00126255933]
  I4: [7.332882e-05, 7.332882e-05, 7.335412e-05]
  thrust_max: 25.5                                # N (Table 1: 17)
  torque_max: 3.0                                 # N·m (Table 1: 2)
actuators: {thrust_max: 25.5, torque_max: 3.0}    # N, N·m (Table 1's vehicle: 17, 2)
controller: {kind: ni_ssmpc}
trajectory:
  circle: {radius: 3.0, period: 100.0, z0: 3.0, z_amplitude: 2.0}
initial: {position: [3.0, 0.0, 1.0]}

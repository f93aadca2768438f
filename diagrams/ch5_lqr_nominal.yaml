# Chapter 5, LQR, nominal plant: circle (5.1-5.2), Table 4 steps, saturation
# Run: tiltrotor run diagrams/ch5_lqr_nominal.yaml --out out/ch5_lqr_nominal
name: ch5_lqr_nominal
description: 'Chapter 5, LQR, nominal plant: circle (5.1-5.2), Table 4 steps, saturation'
duration: 100.0
controller:
  kind: lqr
trajectory:
  circle:
    radius: 3.0
    period: 100.0
    z0: 3.0
    z_amplitude: 2.0
  reference: dissertation
initial:
  position:
  - 3.0
  - 0.0
  - 1.0
disturbances:
  steps:
  - dof: x
    value: 1.0
    time: 15.0
  - dof: y
    value: 1.0
    time: 25.0
  - dof: z
    value: 2.0
    time: 50.0
  - dof: phi
    value: 0.2
    time: 30.0
  - dof: theta
    value: 0.2
    time: 35.0
  - dof: psi
    value: 0.2
    time: 40.0
  - dof: alpha_r
    value: 0.1
    time: 45.0
  - dof: alpha_l
    value: 0.2
    time: 60.0
  - dof: gamma_1
    value: 0.1
    time: 65.0
  - dof: gamma_2
    value: 0.1
    time: 75.0

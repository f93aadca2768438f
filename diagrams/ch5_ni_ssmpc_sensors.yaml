# Chapter 5 (circle, Table 4 steps) with NI-SSMPC closing the loop on the onboard estimate instead of the
# true state: the sensors of Chapter 6 and the estimator of tiltrotor_drake.sensing.estimation (issue 8).
# Run: tiltrotor run diagrams/ch5_ni_ssmpc_sensors.yaml --out out/ch5_ni_ssmpc_sensors
name: ch5_ni_ssmpc_sensors
description: 'Chapter 5, NI-SSMPC on estimated states: IMU, sonar, motion capture,
  servo encoders, 10 Hz load camera, attitude filter + Kalman filter'
duration: 100.0
controller:
  kind: ni_ssmpc
  qp_solver: daqp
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
sensors:
  enabled: true
  imu:
    rate_hz: 250.0
    attitude_std: 0.005
    gyro_std: 0.005
    gyro_bias_std: 0.01
  sonar:
    rate_hz: 20.0
    noise_std: 0.01
  position:
    rate_hz: 100.0
    noise_std: 0.0005
  encoders:
    rate_hz: 83.33333333333333
    resolution: 0.0016
    velocity_std: 0.05
    lowpass_hz: 5.0
  camera:
    rate_hz: 10.0
    focal_px: 600.0
    noise_px: 0.2
    quantize: true
estimation:
  rate_hz: 250.0

# NI-SSMPC tuned by `tiltrotor tune diagrams/tuning/circle_nominal_pm30.yaml` (the knee of its Pareto front,
# docs/tuning.md), flown on the Chapter 5 run: circle (5.1-5.2), Table 4 steps, saturation, nominal plant.
# Run: tiltrotor run ni_ssmpc_tuned --out out/ni_ssmpc_tuned
name: ni_ssmpc_tuned
description: 'NI-SSMPC with tuned weights, horizons and governor (tiltrotor tune), Chapter 5 nominal run'
duration: 100.0
controller:
  kind: ni_ssmpc
  qp_solver: daqp
  horizon: 3                  # N (the dissertation's 5)
  control_horizon: 3          # M (2)
  weights:                    # factors on (4.43-4.45); the groups left out keep the dissertation's weights
    position: 1.145
    load: 1.083
    velocity: 1.33
    integral_position: 1.133
    thrust: 0.3044
    torque: 0.3183
  governor: {position: 0.5113, velocity: 0.5684}   # m, m/s (0.3, 0.5)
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

# tiltrotor tune diagrams/tuning/circle_nominal_pm30.yaml --trials 30 --out /tmp/tune
# The NI-SSMPC's weights, horizons and governor on three short Chapter 5 runs (nominal, +30 %, -30 %:
# circle (5.1-5.2), Table 4 steps, saturation), 30 s each; one trial flies 3 MPC runs and 3 LQR runs.
name: circle_nominal_pm30
cases:
  - {scenario: ch5_ni_ssmpc_nominal, label: nominal}
  - {scenario: ch5_ni_ssmpc_plus30, label: plus30}
  - {scenario: ch5_ni_ssmpc_minus30, label: minus30}
overrides:                              # every case
  - controller.qp_solver=daqp           # the fast QP backend
duration: 30.0                          # s: the Table 4 steps at 15 and 25 s
controllers: [ni_ssmpc]
search:
  weights:                              # factors on (4.43-4.45), log-uniform
    position: [0.25, 4.0]
    velocity: [0.25, 4.0]
    load: [0.25, 4.0]
    integral_position: [0.25, 4.0]
    thrust: [0.25, 4.0]
    torque: [0.25, 4.0]
  horizon: [3, 8]                       # N
  control_horizon: [1, 3]               # M (capped at N)
  governor:
    position: [0.2, 0.6]                # m
    velocity: [0.3, 1.0]                # m/s
objectives: [position_rmse, input_tv]
sampler: nsga2
population: 8
seed: 0
lqr_tolerance: 0.0                      # the MPC's RMSE may not exceed its LQR's on a case the LQR flies
best: knee
baseline: true                          # trial 0: the dissertation's design

# A Monte-Carlo robustness sweep: tiltrotor sweep diagrams/sweeps/robustness.yaml --out sweeps/robustness
# Each sample draws the uncertain quantities below from default_rng([seed, sample]) and runs
# once per controller. The base scenario path is relative to this file.
name: robustness
base: ../ch5_ni_ssmpc_nominal.yaml
controllers: [lqr, i_ssmpc, ni_ssmpc]
samples: 200
seed: 1
duration: 30.0
overrides: [controller.qp_solver=daqp]
wall_time_limit: 300
distributions:
  - {path: uncertainty.mass_scale, kind: uniform, low: 0.7, high: 1.3}
  - {path: uncertainty.cable_length_scale, kind: normal, mean: 1.0, std: 0.1}
  - {path: initial.load_offset, kind: uniform, low: -0.2, high: 0.2, size: 2}
  # A path with [i] must be quoted inside a flow mapping: [ ] would start a YAML list.
  - {path: "disturbances.steps[2].value", kind: uniform, low: 0.0, high: 3.0}

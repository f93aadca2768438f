# The modules mutmut mutates, each with the tests that run against its mutants (the test files that
# exercise the module's behaviour, as pytest arguments; tests marked slow are left out, since each mutant
# reruns them). `python -m tests.mutmut.run` runs them one module at a time.
tiltrotor_drake/sensing/link.py: [tests/test_link.py, tests/test_properties_streams.py, tests/test_slips_sensing.py, tests/test_mutmut_link.py, -m, not slow]
tiltrotor_drake/sensing/estimation.py: [tests/test_estimation.py, tests/test_estimator_noise.py, tests/test_properties_estimator.py, tests/test_slips_sensing.py, tests/test_mutmut_estimation.py, -m, not slow]
tiltrotor_drake/sensing/sensors.py: [tests/test_sensors.py, tests/test_properties_streams.py, tests/test_properties_estimator.py, tests/test_slips_sensing.py, tests/test_sensor_models.py, tests/test_mutmut_sensors.py, -m, not slow]
tiltrotor_drake/experiments/metrics.py: [tests/test_metrics.py, tests/test_metrics_frames.py, tests/test_properties_metrics.py, tests/test_properties_angles.py, tests/test_slips_experiments.py, tests/test_mutmut_metrics.py, -m, not slow]
tiltrotor_drake/experiments/sweep.py: [tests/test_sweep.py, tests/test_sweep_cli.py, tests/test_fuzz_inputs.py, tests/test_slips_experiments.py, tests/test_yaml_bounds.py, -m, not slow]
tiltrotor_drake/systems/disturbances.py: [tests/test_disturbances_gust.py, -m, not slow]
tiltrotor_drake/model/trajectories.py: [tests/test_trajectories.py, tests/test_trajectory_headings.py, -m, not slow]

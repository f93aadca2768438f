# Curated mutations of the layers between the math (the wiring from a scenario to the numbers); run by tests/mutation/harness.py.
# Each: id, module (dotted), function (qualname in it: mse, MpcController._update, outer.<locals>.inner; left out for the
# module's top-level code), original (a Python expression or statements of that function, matched by AST: formatting and
# comments do not matter), replacement, tests (pytest node ids that must fail: keep them few and fast), why (the bug it
# stands for). A mutation of several places gives edits: a list of {function, original, replacement} (module optional).
# A function moved to another module of the package is found there by its qualname; an original that matches no node
# or several, or a function found nowhere or in several modules, fails the check: re-target the entry.
# `python -m tests.mutation.harness --list` prints where each entry applies.

# ------------------------------------------------------------------ metrics
- id: metrics-load-swing-gamma1-only
  module: tiltrotor_drake.experiments.metrics
  function: load_swing
  original: float(np.sqrt(e1**2 + e2**2).max(initial=0.0))
  replacement: float(np.sqrt(e1**2).max(initial=0.0))
  tests: [tests/test_metrics_frames.py]
  why: load-swing metric uses γ₁ only
- id: metrics-load-angle-gamma1-only
  module: tiltrotor_drake.experiments.metrics
  function: load_swing
  original: np.clip(np.cos(g1) * np.cos(g2), -1, 1)
  replacement: np.clip(np.cos(g1), -1, 1)
  tests: [tests/test_metrics_frames.py]
  why: angle from the vertical ignores γ₂
- id: metrics-fallback-steps-zero
  module: tiltrotor_drake.experiments.metrics
  function: solver_stats
  original: out["fallback_steps"] = int((levels > 0).sum())
  replacement: out["fallback_steps"] = 0
  tests: [tests/test_metrics_frames.py]
  why: fallback_steps forced to 0
- id: metrics-fallback-level-3-dropped
  module: tiltrotor_drake.experiments.metrics
  function: solver_stats
  original: range(1, 4)
  replacement: range(1, 3)
  tests: [tests/test_metrics_frames.py]
  why: level-3 fallbacks (LQR) not counted
- id: metrics-qp-failures-off-by-one
  module: tiltrotor_drake.experiments.metrics
  function: solver_stats
  original: (status >= _QP_FAILED).sum()
  replacement: (status > _QP_FAILED).sum()
  tests: [tests/test_metrics_frames.py]
  why: infeasible QPs not counted as failures
- id: metrics-p95-is-p90
  module: tiltrotor_drake.experiments.metrics
  function: solver_stats
  original: np.percentile(t, 95)
  replacement: np.percentile(t, 90)
  tests: [tests/test_metrics_frames.py]
  why: wrong solve-time percentile
- id: metrics-bounds-ignored
  module: tiltrotor_drake.experiments.metrics
  function: compute_metrics
  original: out.update(input_violations(frame, bounds))
  replacement: out.update(input_violations(frame))
  tests: [tests/test_metrics_frames.py]
  why: violations always counted against 0–17 N, ±2 N·m
- id: metrics-duration-from-zero
  module: tiltrotor_drake.experiments.metrics
  function: compute_metrics
  original: float(frame["time"].iloc[-1] - frame["time"].iloc[0])
  replacement: float(frame["time"].iloc[-1])
  tests: [tests/test_metrics_frames.py]
  why: duration is the end time
- id: metrics-state-violations-last-only
  module: tiltrotor_drake.experiments.metrics
  function: state_violations
  original: count += int((ex > 0).sum())
  replacement: count = int((ex > 0).sum())
  tests: [tests/test_metrics_frames.py]
  why: state-box violations counted for the last state only
- id: metrics-mse-without-reference
  module: tiltrotor_drake.experiments.metrics
  function: mse
  original: frame[c].to_numpy() - frame[f"{c}_ref"].to_numpy()
  replacement: frame[c].to_numpy()
  tests: ['tests/test_metrics.py::test_mse_closed_forms']
  why: MSE of the state instead of the error

# ------------------------------------------------------------------ simulate (divergence monitor)
- id: simulate-monitor-raises
  module: tiltrotor_drake.experiments.simulate
  function: _Monitor.__call__
  original: |-
    stop.update(status="diverged", reason=f"position {dev:.1f} m from the reference at t = {t:.3f} s")
    return False
  replacement: |-
    stop.update(status="diverged", reason=f"position {dev:.1f} m from the reference at t = {t:.3f} s")
    raise RuntimeError(stop["reason"])
  tests: ['tests/test_divergence.py::test_position_limit']
  why: divergence monitor raises instead of reporting `diverged`
- id: simulate-monitor-reference-off-by-one
  module: tiltrotor_drake.experiments.simulate
  function: _Monitor.__call__
  original: ref = self.grid.row(k)[0:3] if k is not None else self.reference.evaluate(t).position
  replacement: ref = self.grid.row(k)[1:4] if k is not None else self.reference.evaluate(t).position
  tests: ['tests/test_divergence.py::test_position_limit']
  why: the monitor compares the position with the wrong reference columns (its grid path)
- id: simulate-position-limit-30m
  module: tiltrotor_drake.experiments.simulate
  original: DIVERGED_POSITION_M = 25.0
  replacement: DIVERGED_POSITION_M = 30.0
  tests: ['tests/test_divergence.py::test_position_limit']
  why: position limit not the documented 25 m
- id: simulate-angle-limit-3rad
  module: tiltrotor_drake.experiments.simulate
  original: DIVERGED_ANGLE_RAD = 2.5
  replacement: DIVERGED_ANGLE_RAD = 3.0
  tests: ['tests/test_divergence.py::test_angle_limit']
  why: angle limit not the documented 2.5 rad
- id: simulate-load-angles-unmonitored
  module: tiltrotor_drake.experiments.simulate
  original: _MONITORED_ANGLES = (3, 4, 6, 7, 8, 9)
  replacement: _MONITORED_ANGLES = (3, 4, 6, 7)
  tests: ['tests/test_divergence.py::test_angle_limit']
  why: a load swinging over the top is not a divergence
- id: simulate-altitude-unmonitored
  module: tiltrotor_drake.experiments.simulate
  function: _Monitor.__call__
  original: dev = max(abs(float(x[0] - ref[0])), abs(float(x[1] - ref[1])), abs(float(x[2] - ref[2])))
  replacement: dev = max(abs(float(x[0] - ref[0])), abs(float(x[1] - ref[1])))
  tests: ['tests/test_divergence.py::test_position_limit']
  why: a falling vehicle is never stopped
- id: simulate-metrics-default-bounds
  module: tiltrotor_drake.experiments.simulate
  function: run_scenario
  original: compute_metrics(frame, input_bounds(scenario))
  replacement: compute_metrics(frame)
  tests: ['tests/test_closed_loop_wiring.py::test_metrics_count_violations_against_the_scenario_bounds']
  why: a run's violations ignore its actuator bounds
- id: simulate-timeout-is-diverged
  module: tiltrotor_drake.experiments.simulate
  function: _Monitor.__call__
  original: stop.update(status="timeout", reason=f"wall-clock limit {self.wall_time_limit:g} s reached at t = {t:.3f} s")
  replacement: stop.update(status="diverged", reason=f"wall-clock limit {self.wall_time_limit:g} s reached at t = {t:.3f} s")
  tests: ['tests/test_simulate.py::test_wall_time_limit']
  why: wall-clock stop reported as divergence

# ------------------------------------------------------------------ closed-loop builder
- id: closed-loop-torque-saturation-17
  module: tiltrotor_drake.systems.config
  edits:
    - function: ActuatorConfig.lower
      original: return (self.thrust_min, self.thrust_min, -self.torque_max, -self.torque_max)
      replacement: return (self.thrust_min, self.thrust_min, -self.thrust_max, -self.thrust_max)
    - function: ActuatorConfig.upper
      original: return (self.thrust_max, self.thrust_max, self.torque_max, self.torque_max)
      replacement: return (self.thrust_max, self.thrust_max, self.thrust_max, self.thrust_max)
  tests: ['tests/test_closed_loop_wiring.py::test_saturation_clips_every_input_at_the_scenario_bounds']
  why: torque saturation at ±17 N·m instead of ±torque_max
- id: closed-loop-mpc-default-input-bounds
  module: tiltrotor_drake.systems.closed_loop
  function: MakeMpcSettings
  original: |-
    settings_cls(
        prediction_horizon=c.horizon,
        sample_time=c.sample_time,
        state_constraints=c.state_constraints,
        prediction=c.prediction,
        backend=c.qp_solver,
        constraint_horizon=c.constraint_horizon,
        box_relaxation=c.box_relaxation,
        input_lower=a.lower, input_upper=a.upper,
        arena=c.arena,
        state_box=c.state_box,
        integral_limit=c.integral_limit,
        **horizons,
    )
  replacement: |-
    settings_cls(
        prediction_horizon=c.horizon,
        sample_time=c.sample_time,
        state_constraints=c.state_constraints,
        prediction=c.prediction,
        backend=c.qp_solver,
        constraint_horizon=c.constraint_horizon,
        box_relaxation=c.box_relaxation,

        arena=c.arena,
        state_box=c.state_box,
        integral_limit=c.integral_limit,
        **horizons,
    )
  tests: ['tests/test_closed_loop_wiring.py::test_mpc_plans_and_applies_inputs_within_the_scenario_bounds']
  why: the MPC plans with the default bounds (0–17 N, ±2 N·m) instead of the scenario's actuator limits
- id: closed-loop-step-arguments-swapped
  module: tiltrotor_drake.experiments.diagram_config
  function: disturbance_config
  original: DisturbanceStep(s.dof, s.time, s.value)
  replacement: DisturbanceStep(s.dof, s.value, s.time)
  tests: ['tests/test_closed_loop_wiring.py::test_disturbance_source_follows_the_scenario']
  why: step time and value swapped
- id: closed-loop-gust-arguments-swapped
  module: tiltrotor_drake.experiments.diagram_config
  function: disturbance_config
  original: WindGust(g.dof, g.start, g.duration, g.value)
  replacement: WindGust(g.dof, g.start, g.value, g.duration)
  tests: ['tests/test_closed_loop_wiring.py::test_disturbance_source_follows_the_scenario']
  why: gust duration and peak swapped
- id: closed-loop-initial-velocity-ignored
  module: tiltrotor_drake.systems.closed_loop
  function: InitialState
  original: x0[10:13] = np.asarray(ini.velocity, dtype=float)
  replacement: x0[10:13] = 0.0
  tests: ['tests/test_closed_loop_wiring.py::test_initial_state_takes_position_velocity_and_load_offset']
  why: initial.velocity ignored

# ------------------------------------------------------------------ scenarios
- id: scenarios-cable-length-scale-ignored
  module: tiltrotor_drake.experiments.scenarios.uncertainty
  function: UncertaintyConfig.apply
  original: params.cable_length * self.cable_length_scale
  replacement: params.cable_length
  tests: [tests/test_uncertainty_scales.py]
  why: cable_length_scale ignored
- id: scenarios-m3-unscaled
  module: tiltrotor_drake.experiments.scenarios.uncertainty
  function: UncertaintyConfig.apply
  original: params.m3 * self.mass_scale
  replacement: params.m3
  tests: [tests/test_uncertainty_scales.py]
  why: left rotor mass not scaled
- id: scenarios-load-inertia-unscaled
  module: tiltrotor_drake.experiments.scenarios.uncertainty
  function: UncertaintyConfig.apply
  original: s(params.I4, self.load_mass_scale)
  replacement: params.I4
  tests: [tests/test_uncertainty_scales.py]
  why: load inertia not scaled with its mass
- id: scenarios-inertia-scaled-by-mass
  module: tiltrotor_drake.experiments.scenarios.uncertainty
  function: UncertaintyConfig.apply
  original: s(params.I2, self.inertia_scale)
  replacement: s(params.I2, self.mass_scale)
  tests: [tests/test_uncertainty_scales.py]
  why: a rotor inertia follows the mass scale
- id: scenarios-arena-axes-swapped
  module: tiltrotor_drake.experiments.scenarios.arena
  function: ArenaConfig.box
  original: return Arena(tuple(self.x), tuple(self.y), tuple(self.z))
  replacement: return Arena(tuple(self.y), tuple(self.x), tuple(self.z))
  tests: ['tests/test_scenarios.py::test_arena_and_state_box_from_yaml_and_set']
  why: arena x and y bounds swapped on the way to the controller
- id: scenarios-state-box-angle-for-heading
  module: tiltrotor_drake.experiments.scenarios.controller
  function: StateBoxConfig.box
  original: return StateBox(self.angle, self.heading_error, self.velocity, self.angular_rate, self.integral)
  replacement: return StateBox(self.angle, self.angle, self.velocity, self.angular_rate, self.integral)
  tests: ['tests/test_scenarios.py::test_arena_and_state_box_from_yaml_and_set']
  why: controller.state_box.heading_error ignored (the angle bound used for it)

# ------------------------------------------------------------------ sweep
- id: sweep-status-forced-ok
  module: tiltrotor_drake.experiments.sweep
  function: run_case
  original: 'row.update({"status": results.status, "reason": results.reason})'
  replacement: 'row.update({"status": "ok", "reason": results.reason})'
  tests: ['tests/test_sweep_cli.py::test_sweep_command_with_one_diverging_case_among_good_ones']
  why: a diverged case reported ok
- id: sweep-one-seed-for-all-samples
  module: tiltrotor_drake.experiments.sweep
  function: make_cases
  original: scenario["seed"] = int(spec.seed * 100003 + sample)
  replacement: scenario["seed"] = int(spec.seed)
  tests: ['tests/test_sweep_cli.py::test_cases_get_their_own_seed_and_values']
  why: every sample draws the same sensor noise
- id: sweep-list-inputs-collapsed
  module: tiltrotor_drake.experiments.sweep
  function: _input_columns
  original: row[f"in:{path}[{i}]"] = v
  replacement: row[f"in:{path}"] = v
  tests: ['tests/test_sweep_cli.py::test_run_case_turns_any_error_into_a_row']
  why: list-valued inputs overwrite each other
- id: sweep-case-errors-escape
  module: tiltrotor_drake.experiments.sweep
  function: run_case
  original: Exception
  replacement: RuntimeError
  tests: ['tests/test_sweep_cli.py::test_run_case_turns_any_error_into_a_row']
  why: an invalid case raises on the worker instead of becoming a row
- id: sweep-resume-reruns-everything
  module: tiltrotor_drake.experiments.sweep
  function: run_cases
  original: todo = [c for c in cases if c["case_id"] not in done]
  replacement: todo = list(cases)
  tests: ['tests/test_sweep.py::test_resume_runs_only_missing_cases']
  why: resuming recomputes finished cases
- id: sweep-summary-counts-failures-as-ok
  module: tiltrotor_drake.experiments.sweep
  function: _controller_table
  original: ok = group[group["status"] == "ok"]
  replacement: ok = group
  tests: ['tests/test_sweep_cli.py::test_sweep_command_with_one_diverging_case_among_good_ones']
  why: summary.md success rate always 100 %
- id: sweep-summary-best-as-worst
  module: tiltrotor_drake.experiments.sweep
  function: _worst_cases
  original: frame[frame["status"] == "ok"].sort_values("position_mse", ascending=False)
  replacement: frame[frame["status"] == "ok"].sort_values("position_mse", ascending=True)
  tests: ['tests/test_sweep_cli.py::test_sweep_command_with_one_diverging_case_among_good_ones']
  why: summary.md lists the best cases as the worst
- id: sweep-scheduler-ignored
  module: tiltrotor_drake.experiments.sweep
  function: cli_main
  original: |-
    run_sweep(spec, base, args.out, workers=args.workers, scheduler=args.scheduler,
                      progress=not args.no_progress, overwrite=args.overwrite)
  replacement: |-
    run_sweep(spec, base, args.out, workers=args.workers, scheduler=None,
                      progress=not args.no_progress, overwrite=args.overwrite)
  tests: ['tests/test_sweep_cli.py::test_sweep_command_passes_the_scheduler_and_workers_on']
  why: --scheduler silently runs a LocalCluster
- id: sweep-same-draw-every-sample
  module: tiltrotor_drake.experiments.sweep
  function: sample_values
  original: rng = np.random.default_rng([spec.seed, sample])
  replacement: rng = np.random.default_rng(spec.seed)
  tests: ['tests/test_sweep.py::test_same_seed_same_cases']
  why: every sample draws the same values

# ------------------------------------------------------------------ sensing, estimation, link wiring
- id: sensor-loop-imu-stds-swapped
  module: tiltrotor_drake.experiments.diagram_config
  function: sensor_suite
  original: ImuModel(s.imu.rate_hz, s.imu.attitude_std, s.imu.gyro_std, s.imu.gyro_bias_std)
  replacement: ImuModel(s.imu.rate_hz, s.imu.gyro_std, s.imu.attitude_std, s.imu.gyro_bias_std)
  tests: ['tests/test_closed_loop_wiring.py::test_sensor_models_take_every_scenario_field']
  why: IMU attitude and gyro noise swapped
- id: sensor-loop-sonar-quantization-variance
  module: tiltrotor_drake.systems.sensor_loop
  function: make_estimator
  original: s.sonar.resolution**2 / 12.0
  replacement: s.sonar.resolution**2 / 6.0
  tests: ['tests/test_closed_loop_wiring.py::test_estimator_is_tuned_to_the_scenario']
  why: estimator's sonar variance not noise ⊕ uniform quantization
- id: sensor-loop-walk-groups
  module: tiltrotor_drake.systems.sensor_loop
  function: make_estimator
  original: '[e.disturbance_walk] * 3 + [e.angular_disturbance_walk] * 5'
  replacement: '[e.disturbance_walk] * 5 + [e.angular_disturbance_walk] * 3'
  tests: ['tests/test_closed_loop_wiring.py::test_estimator_is_tuned_to_the_scenario']
  why: force walk applied to φ, θ
- id: sensor-loop-latency-jitter-swapped
  module: tiltrotor_drake.experiments.diagram_config
  function: link_settings
  original: |-
    LinkSettings(period=scenario.link_period(), loss_probability=k.loss_probability, loss_model=model,
                        burst_length=k.burst_length, latency=k.latency, jitter=k.jitter, timeout=k.timeout)
  replacement: |-
    LinkSettings(period=scenario.link_period(), loss_probability=k.loss_probability, loss_model=model,
                        burst_length=k.burst_length, latency=k.jitter, jitter=k.latency, timeout=k.timeout)
  tests: ['tests/test_closed_loop_wiring.py::test_link_settings_take_every_scenario_field']
  why: link latency and jitter swapped
- id: estimation-translation-cross-term-x10
  module: tiltrotor_drake.sensing.estimation
  function: translation_model
  original: block = np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]]) * q
  replacement: block = np.array([[dt**3 / 3, 10 * dt**2 / 2], [10 * dt**2 / 2, dt]]) * q
  tests: ['tests/test_estimation.py::test_zoh_and_translation_model_match_the_double_integrator']
  why: a cross term of the process noise × 10
- id: estimation-walk-not-squared
  module: tiltrotor_drake.sensing.estimation
  function: LinearVehicleModel.build
  original: np.asarray(disturbance_walk, dtype=float) ** 2 * np.ones(nq)
  replacement: np.asarray(disturbance_walk, dtype=float) * np.ones(nq)
  tests: [tests/test_estimator_noise.py]
  why: random-walk intensity used as a variance
- id: sensing-sonar-rate-channel
  module: tiltrotor_drake.sensing.sensors
  function: SonarModel.exact_rate
  original: return x[[12]]
  replacement: return x[[2]]
  tests: ['tests/test_sensor_models.py::test_exact_rate_is_the_derivative_of_the_value']
  why: continuous sonar's rate channel reads z instead of ż
- id: sensing-quantize-floor
  module: tiltrotor_drake.sensing.sensors
  function: quantize
  original: np.round(v / resolution) * resolution
  replacement: np.floor(v / resolution) * resolution
  tests: ['tests/test_sensor_models.py::test_quantize_rounds_to_the_nearest_step']
  why: quantization biased by half a step
- id: sensing-noise-streams-shared
  module: tiltrotor_drake.sensing.sensors
  function: sample_generator
  original: '[int(seed) & 0xFFFFFFFF, kind.value, int(sample) & 0xFFFFFFFFFFFF]'
  replacement: '[int(seed) & 0xFFFFFFFF, int(sample) & 0xFFFFFFFFFFFF]'
  tests: ['tests/test_sensor_models.py::test_each_sensor_has_its_own_noise_stream']
  why: all sensors draw the same noise stream

# ------------------------------------------------------------------ disturbances
- id: disturbances-step-on-after-its-time
  module: tiltrotor_drake.systems.disturbances
  function: step_disturbance
  original: t >= s.time
  replacement: t > s.time
  tests: ['tests/test_closed_loop_wiring.py::test_disturbance_source_follows_the_scenario']
  why: a step is off at its switch time
- id: disturbances-steps-do-not-add
  module: tiltrotor_drake.systems.disturbances
  function: step_disturbance
  original: out[s.index] += s.value
  replacement: out[s.index] = s.value
  tests: ['tests/test_closed_loop_wiring.py::test_disturbance_source_follows_the_scenario']
  why: Table 4 steps on one coordinate do not accumulate

# ------------------------------------------------------------------ MPC wrapper
- id: mpc-wrapper-extrapolation-off-by-one
  module: tiltrotor_drake.systems.mpc_controller
  function: extrapolate_reference
  original: tau = sample_time * np.arange(1, horizon + 1)[:, None]
  replacement: tau = sample_time * np.arange(0, horizon)[:, None]
  tests: [tests/test_reference_extrapolation.py]
  why: extrapolate_reference off by one sample
- id: mpc-wrapper-yaw-not-extrapolated
  module: tiltrotor_drake.systems.mpc_controller
  function: extrapolate_reference
  original: out[:, 5] += x_r[15] * tau[:, 0]
  replacement: out[:, 5] += 0.0 * tau[:, 0]
  tests: ['tests/test_reference_extrapolation.py::test_constant_acceleration_is_extrapolated_exactly']
  why: ψ held over the horizon
- id: mpc-wrapper-trajectory-off-by-one
  module: tiltrotor_drake.systems.mpc_controller
  function: MpcController._horizon_reference
  original: return states[1:].copy(), accs[:-1].copy()
  replacement: return states[:-1].copy(), accs[:-1].copy()
  tests: ['tests/test_reference_extrapolation.py::test_controller_samples_the_trajectory_at_k_plus_i']
  why: the sampled horizon reference starts at k instead of k+1
- id: mpc-wrapper-previous-input-forgotten
  module: tiltrotor_drake.control.fast_mpc
  function: sample
  original: out[u0 + i] = res[4 + i]
  replacement: out[u0 + i] = 0.0
  tests: ['tests/test_chapter5_regression.py::test_chapter5_20s_indices_match_the_independent_path[i_ssmpc-nominal]']
  why: I-SSMPC forgets ũ(k−1) (the controller sample kernel, every accepted hard QP)
- id: mpc-python-path-previous-input-forgotten
  module: tiltrotor_drake.control.sampled
  function: SampledMpc._python_sample
  original: new_memory[lay.u_error] = step.u_error
  replacement: new_memory[lay.u_error] = 0.0
  tests: ['tests/test_fast_mpc.py::test_kernel_and_python_path_log_the_same_closed_loop[none-i_ssmpc]']
  why: I-SSMPC forgets ũ(k−1) on the Python path (samples whose hard QP failed; all with use_sample_kernel off)
- id: mpc-kernel-grid-horizon-from-k
  module: tiltrotor_drake.control.fast_mpc
  function: sample_on_grid
  original: rows[1:, x0:x1].copy()
  replacement: rows[:-1, x0:x1].copy()
  tests: ['tests/test_fast_mpc.py::test_kernel_and_python_path_log_the_same_closed_loop[none-i_ssmpc]']
  why: the controller kernel reads the horizon reference x_r(k…k+N−1) from the grid instead of x_r(k+1…k+N)
- id: mpc-kernel-memory-not-the-current
  module: tiltrotor_drake.systems.mpc_controller
  function: MpcController._update
  original: memory = discrete_state.get_mutable_value(self._memory_index)
  replacement: memory = discrete_state.get_mutable_value(self._memory_index) * 0.0
  tests: ['tests/test_chapter5_regression.py::test_chapter5_20s_indices_match_the_independent_path[ni_ssmpc-nominal]']
  why: the kernel path reads a memory that is not the controller's current one (the preloaded update values)
- id: mpc-wrapper-integral-frozen
  module: tiltrotor_drake.control.fast_mpc
  function: sample
  original: out[i0 + i] = xi_world[i]
  replacement: out[i0 + i] = mem[i0 + i]
  tests: ['tests/test_chapter5_regression.py::test_chapter5_20s_indices_match_the_independent_path[ni_ssmpc-nominal]']
  why: the integral states never integrate (the controller sample kernel)
- id: mpc-python-path-integral-frozen
  module: tiltrotor_drake.control.sampled
  function: SampledMpc._python_sample
  original: new_memory[lay.integral] = xi_world
  replacement: new_memory[lay.integral] = memory[lay.integral]
  tests: ['tests/test_fast_mpc.py::test_kernel_and_python_path_log_the_same_closed_loop[none-ni_ssmpc]']
  why: the integral states never integrate on the Python path

# ------------------------------------------------------------------ added after the first full run
- id: simulate-non-finite-unchecked
  module: tiltrotor_drake.experiments.simulate
  function: _Monitor.__call__
  original: not math.isfinite(float(x.sum()))
  replacement: 'False'
  tests: ['tests/test_divergence.py::test_non_finite_state']
  why: a NaN state is left to crash the plant (status failed) instead of stopping as diverged

# ------------------------------------------------------------------ MPC state box relaxed to the fallback's plan
- id: mpc-box-relaxation-off-by-default
  module: tiltrotor_drake.control.mpc.settings
  function: MpcSettings
  original: 'box_relaxation: BoxRelaxation = BoxRelaxation.FALLBACK'
  replacement: 'box_relaxation: BoxRelaxation = BoxRelaxation.NONE'
  tests: ['tests/test_speed_paths.py::test_box_rows_the_fallback_plan_violates_are_widened_to_it_on_both_paths']
  why: the literal box again (both MPCs flip on the all-steps −30 % hover that the LQR survives)
- id: fastqp-relax-lower-side-dropped
  module: tiltrotor_drake.control.qp_step_kernels
  function: relax
  original: relaxable = flags[q, 2] != 0.0
  replacement: relaxable = flags[q, 2] == 0.0
  tests: ['tests/test_speed_paths.py::test_box_rows_the_fallback_plan_violates_are_widened_to_it_on_both_paths']
  why: the fallback relaxation widens the rows of the blocks that forbid it and leaves the others literal
- id: fastqp-kernel-relax-lower-side-dropped
  module: tiltrotor_drake.control.qp_step_kernels
  function: relax
  original: rlo[r] = min(rlo[r], y, rref[r])
  replacement: pass
  tests: ['tests/test_speed_paths.py::test_box_rows_the_fallback_plan_violates_are_widened_to_it_on_both_paths']
  why: the fast path's one-call relaxation (_relax_to_fallback) does not widen rows below the box

# ------------------------------------------------------------------ reference on the sample grid (ReferenceGrid)
- id: refgrid-roll-off-by-one
  module: tiltrotor_drake.model.reference_grid
  function: ReferenceGrid._fill
  original: self._compute(store[keep:n], k + keep)
  replacement: self._compute(store[keep:n], k + keep + 1)
  tests: ['tests/test_reference_grid.py::test_grid_rows_equal_the_reference_vector']
  why: after a roll the fresh rows of a chunk are one sample late
- id: refgrid-yaw-acceleration-dropped
  module: tiltrotor_drake.model.reference_grid
  function: ReferenceGrid._compute
  original: qdd[:, 5] = s.yaw_acceleration
  replacement: pass
  tests: ['tests/test_reference_grid.py::test_grid_rows_equal_the_reference_vector[waypoints]']
  why: u_r (2.61) of the grid ignores ψ̈_r
- id: refgrid-nearest-row-off-grid
  module: tiltrotor_drake.model.reference_grid
  function: ReferenceGrid.index
  original: k >= 0 and k * self.sample_time == t
  replacement: k >= 0
  tests: ['tests/test_reference_grid.py::test_reference_source_reads_the_grid_on_grid_and_computes_off_grid']
  why: a time off the grid (a logger at another rate, Eval at any t) gets the nearest sample's reference
- id: refgrid-horizon-starts-at-k
  module: tiltrotor_drake.model.reference_grid
  function: ReferenceGrid.horizon
  original: return rows[1:, REFERENCE_STATE].copy(), rows[:-1, REFERENCE_ACCELERATION].copy()
  replacement: return rows[:-1, REFERENCE_STATE].copy(), rows[:-1, REFERENCE_ACCELERATION].copy()
  tests: ['tests/test_reference_grid.py::test_mpc_horizon_from_the_grid_equals_the_per_sample_path']
  why: the MPC's horizon reference from the grid is x_r(k…k+N−1) instead of x_r(k+1…k+N)
- id: refgrid-pinv-not-refreshed
  module: tiltrotor_drake.model._reference_kernel
  function: reference_inputs
  original: not same
  replacement: not have
  tests: ['tests/test_reference_grid.py::test_grid_rows_equal_the_reference_vector[helix-facing-velocity]']
  why: B(q_r)⁺ of the first row reused while ψ_r turns
- id: fullstate-inertia-dropped
  module: tiltrotor_drake.model._reference_kernel
  function: _balance
  original: return B @ z[6:10] - (M @ qdd + Cqd + mu * qd + G), B
  replacement: return B @ z[6:10] - (Cqd + mu * qd + G), B
  tests: ['tests/test_reference_full_state.py::test_constant_acceleration_reference_is_a_static_balance_of_the_model']
  why: the full-state balance without M·q̈_r is the hover equilibrium again (no tilt into the acceleration)
- id: fullstate-rate-sign
  module: tiltrotor_drake.model._reference_kernel
  function: full_state_rows
  original: rate = -np.linalg.solve(J, (f_plus - f_minus) / span[i])
  replacement: rate = np.linalg.solve(J, (f_plus - f_minus) / span[i])
  tests: ['tests/test_reference_full_state.py::test_full_state_rates_are_the_derivatives_of_the_angles_along_the_trajectory']
  why: the implicit function theorem's ż = −J⁻¹·∂F/∂t with the wrong sign (the rates oppose the angles' motion)
- id: heading-offset-evaluate-many-is-the-base
  module: tiltrotor_drake.systems.meshcat_scene.controls
  function: HeadingOffset.evaluate_many
  original: return dataclasses.replace(base, yaw=base.yaw + offsets[:, 0], yaw_rate=base.yaw_rate + offsets[:, 1])
  replacement: return base
  tests: ['tests/test_reference_grid.py::test_heading_offset_evaluate_many_keeps_the_offset']
  why: evaluate_many of a HeadingOffset forgets the slider's offset (the base's, as __getattr__ would give)

# ------------------------------------------------------------------ fused MPC step and controller sample (DAQP's C entry)
- id: fused-step-warm-start-sides-swapped
  module: tiltrotor_drake.control.qp_step_kernels
  function: _daqp_solve
  original: sense[k] = 1 if lam[k] > 0 else (3 if lam[k] < 0 else 0)
  replacement: sense[k] = 3 if lam[k] > 0 else (1 if lam[k] < 0 else 0)
  tests: ['tests/test_daqp_c.py::test_fused_warm_start_resolves_the_same_qp_in_at_most_one_iteration']
  why: the next solve starts from the last working set with each bound on the wrong side
- id: fused-step-warm-start-never-kept
  module: tiltrotor_drake.control.qp_step_kernels
  function: _daqp_solve
  original: opts[O_WARM_VALID] = 1
  replacement: opts[O_WARM_VALID] = 0
  tests: ['tests/test_daqp_c.py::test_fused_step_equals_the_python_path_sample_by_sample[NI frozen-every sample by DAQP]']
  why: the fused step cold-starts DAQP where the Python path warm-starts it (the docstring's claim)
- id: sample-kernel-cost-without-constant
  module: tiltrotor_drake.control.fast_mpc
  function: _write_log
  original: out[first + 6] = qp[R_OBJ] + qp[R_C]
  replacement: out[first + 6] = qp[R_OBJ]
  tests: ['tests/test_fast_mpc.py::test_kernel_and_python_path_log_the_same_closed_loop[fallback-ni_ssmpc]']
  why: the logged cost J of the kernel path drops the constant fᵀW_y f
- id: fused-step-check-tolerance-unset
  module: tiltrotor_drake.control.fast_qp
  function: FastQp.bind_daqp
  original: self._tol[0], self._tol[1] = feasibility_tol, active_tol
  replacement: pass
  tests: ['tests/test_daqp_c.py::test_fused_step_equals_the_python_path_sample_by_sample[NI frozen-every sample by DAQP]']
  why: the fused step checks DAQP's answer with zero tolerances, not the configured ones
- id: lqr-sample-kernel-integral-frozen
  module: tiltrotor_drake.control.fast_heading
  function: lqr_sample
  original: out[4 + i] = xi[i] + sample_time * world[i]
  replacement: out[4 + i] = xi[i]
  tests: ['tests/test_speed_paths.py::test_fused_lqr_update_equals_the_numpy_heading_path']
  why: the LQR's one-call sample never integrates the position and heading errors

# ------------------------------------------------------------------ the plant kernel, the figures, the workers
- id: plant-non-pd-mass-matrix-ignored
  module: tiltrotor_drake.systems.plant
  function: _PlantMethods._float_derivative
  original: code == 3
  replacement: code == 99
  tests: ['tests/test_plant.py::test_mass_matrix_that_is_not_positive_definite_raises_naming_it']
  why: the plant returns the half-written derivative of a kernel whose Cholesky factor met a non-PD M
- id: figure-layout-tick-labels-unmeasured
  module: tiltrotor_drake.experiments.plotting
  function: _fixed_layout
  original: need[k % cols] = max(need[k % cols], _ytick_label_width(fig, ax, renderer))
  replacement: need[k % cols] = 0.4
  tests: ['tests/test_plotting.py::test_fixed_layout_keeps_every_label_inside_the_figure_and_off_the_other_panels']
  why: the fixed layout assumes narrow y tick labels (they leave the figure or reach the next panel)
- id: figure-columns-without-references
  module: tiltrotor_drake.experiments.figure_groups
  function: figure_columns
  original: |-
    return ({"time", "psi_ref"} | {f"F_{c}" for c in COORDINATE_NAMES} | set(signals)
            | {f"{s}_ref" for s in signals})
  replacement: |-
    return ({"time", "psi_ref"} | {f"F_{c}" for c in COORDINATE_NAMES} | set(signals)
            )
  tests: ['tests/test_plotting.py::test_figure_columns_are_all_a_figure_reads']
  why: the protocol's figures read the saved runs without the references they draw
- id: protocol-figures-before-their-runs
  module: tiltrotor_drake.experiments.protocol.figures
  function: ready_figure_tasks
  original: key not in submitted and (needs.get(task["prefix"], set()) & expected) <= finished
  replacement: key not in submitted
  tests: ['tests/test_reproduce.py::test_figures_become_ready_when_all_their_runs_have_finished']
  why: a figure is drawn before all of its runs have finished (with the runs that happen to be done)
- id: protocol-claims-ties-count-as-lower
  module: tiltrotor_drake.experiments.protocol.claims
  function: _compare
  original: is_tie(a, b, tie)
  replacement: 'False'
  tests: ['tests/test_reproduce.py::test_ties_within_one_percent_are_not_lower']
  why: two values within 1 % of each other count as one lower than the other
- id: protocol-claims-record-tie-ignored
  module: tiltrotor_drake.experiments.protocol.claims
  function: judge_ranking
  original: 'held = {b: _compare(claim.with_baseline(b), value, claim.tie) for b in ev.baselines}'
  replacement: 'held = {b: _compare(claim.with_baseline(b), value) for b in ev.baselines}'
  tests: ['tests/test_reproduce.py::test_the_claims_are_a_table_of_records']
  why: a claim record's own tie tolerance is ignored (every claim is judged with 1 %)
- id: protocol-claims-floor-never-consulted
  module: tiltrotor_drake.experiments.protocol.claims
  function: judge_ranking
  original: physical = _floor_reason(claim, ev)
  replacement: physical = ""
  tests: ['tests/test_reproduce.py::test_load_angle_claim_against_the_static_floor']
  why: the load-angle claims end in "differs" where the γ static floor makes them not reproducible on this model
- id: protocol-workers-spawned-not-forked
  module: tiltrotor_drake.experiments.workers
  function: context
  original: ctx = multiprocessing.get_context("forkserver")
  replacement: return multiprocessing.get_context("spawn")
  tests: ['tests/test_reproduce.py::test_worker_pool_forks_preloaded_workers']
  why: the protocol's workers are fresh interpreters that import everything again
- id: plant-kernel-friction-sign
  module: tiltrotor_drake.model._generated_model_float
  function: derivative_into
  original: rhs[i] = s + f_ext[i] - Cqd[i] - mu[i] * qd[i] - G[i]
  replacement: rhs[i] = s + f_ext[i] - Cqd[i] + mu[i] * qd[i] - G[i]
  tests: ['tests/test_speed_paths.py::test_checked_kernel_equals_the_generic_model_and_flags_non_finite_values']
  why: the plant kernel's derivative pushes the tilts and load angles with their friction instead of damping them
- id: figures-kept-without-agg-canvas
  module: tiltrotor_drake.experiments.plotting
  function: _empty
  original: FigureCanvasAgg(fig)
  replacement: pass
  tests: ['tests/test_plotting.py::test_a_kept_figure_draws_the_same_png_as_a_new_one']
  why: a kept figure measures its tick labels by a character count and places its panels differently from a new one
- id: figures-kept-panels-not-reset
  module: tiltrotor_drake.experiments.plotting
  function: _empty
  original: |-
    fig.subplots_adjust(**{k: plt.rcParams[f"figure.subplot.{k}"] for k in ("left", "right", "bottom", "top",
                                                                            "wspace", "hspace")})
  replacement: |-
    fig.subplots_adjust(**{k: getattr(fig.subplotpars, k) for k in ("left", "right", "bottom", "top",
                                                                            "wspace", "hspace")})
  tests: ['tests/test_plotting.py::test_a_kept_figure_has_the_limits_of_a_new_one']
  why: a kept figure's data limits differ from a new figure's in the last bits (the panels are not where a new figure has them)
- id: figures-kept-under-another-style
  module: tiltrotor_drake.experiments.plotting
  function: _blank_panels
  original: fig = kept if kept is not None and kept._tiltrotor_rc == dict(plt.rcParams) else None
  replacement: fig = kept if kept is not None else None
  tests: ['tests/test_plotting.py::test_a_kept_figure_is_not_reused_under_other_rcparams']
  why: a figure made under one matplotlib style is reused under another, with the old style's ticks
- id: figures-zoom-counts-the-step-line
  module: tiltrotor_drake.experiments.plotting
  function: _zoom
  original: |-
    [line.get_ydata()[(line.get_xdata() >= t0) & (line.get_xdata() <= t1)] for line in ax.get_lines()
          if len(line.get_xdata()) > 2 and line.get_label() != _STEPS]
  replacement: |-
    [line.get_ydata()[(line.get_xdata() >= t0) & (line.get_xdata() <= t1)] for line in ax.get_lines()
          if len(line.get_xdata()) > 2]
  tests: ['tests/test_plotting.py::test_zoom_window_scales_to_the_data_inside']
  why: a zoom window's y axis spans the disturbance-step line's axes coordinates (0 to 1) instead of the data
- id: cli-exit-skips-atexit
  module: tiltrotor_drake.cli
  function: exit_now
  original: _exit_status[:] = [code]
  replacement: os._exit(code)
  tests: ['tests/test_cli.py::test_exit_now_runs_the_exit_handlers_flushes_and_keeps_the_status']
  why: the console script ends without running the exit handlers (multiprocessing's, logging's, temporary files)
- id: cli-exit-keeps-the-teardown
  module: tiltrotor_drake.cli
  original: atexit.register(_end_without_teardown)
  replacement: 'pass  # atexit.register(_end_without_teardown)'
  tests: ['tests/test_cli.py::test_exit_now_skips_the_interpreter_teardown']
  why: every command line spends about a second freeing its modules (numba's LLVM, pydrake) before it ends
- id: numba-cache-hook-installs-nothing
  module: tiltrotor_drake._numba_cache
  function: _AfterNumba.find_spec.<locals>.exec_module
  original: install()
  replacement: pass
  tests: ['tests/test_numba_cache.py::test_the_package_does_not_import_numba_but_stamps_kernels_defined_after_it']
  why: kernels defined after numba's first import are cached under numba's own key (stale callees after an edit)
- id: numba-cache-stamp-ignores-callees
  module: tiltrotor_drake._numba_cache
  function: _stamped.<locals>.get_source_stamp
  original: return (base.get_source_stamp(self), stamp(self.package_file))
  replacement: return base.get_source_stamp(self)
  tests: ['tests/test_numba_cache.py::test_package_kernels_use_the_stamped_locator_and_others_do_not']
  why: a kernel's cache stays valid after an edit of a kernel file it calls into (the old callee keeps running)
- id: numba-cache-index-always-found
  module: tiltrotor_drake._numba_cache
  function: has_cache_index
  original: return cache_path is None or any(pathlib.Path(cache_path).glob(f"{name}*.nbi"))
  replacement: return True
  tests: ['tests/test_numba_cache.py::test_has_cache_index_sees_the_index_numba_writes']
  why: a kernel compiled for the first time (25 s) says nothing before it starts
- id: closed-loop-imports-the-meshcat-scene
  module: tiltrotor_drake.systems.closed_loop
  original: from tiltrotor_drake.systems.mpc_controller import MpcController
  replacement: |-
    from tiltrotor_drake.systems.mpc_controller import MpcController
    from tiltrotor_drake.systems.meshcat_scene import HeadingOffset  # noqa: F401
  tests: ['tests/test_layers.py::test_a_closed_loop_on_the_el_plant_imports_neither_multibody_nor_meshcat']
  why: every closed loop (a protocol worker's, a sweep case's) imports pydrake.multibody and pydrake.geometry
- id: package-imports-its-names-eagerly
  module: tiltrotor_drake
  original: from tiltrotor_drake import _numba_cache
  replacement: |-
    from tiltrotor_drake import _numba_cache  # noqa: F401 — first: keys numba's cache on every kernel file
    from tiltrotor_drake.systems.plant import TiltrotorPlant
  tests: ['tests/test_layers.py::test_the_package_imports_its_public_names_on_first_use']
  why: importing the command line imports Drake, before reproduce can start its fork server
- id: fork-server-does-not-freeze
  module: tiltrotor_drake.experiments._worker_preload
  original: gc.freeze()
  replacement: pass
  tests: ['tests/test_reproduce.py::test_worker_pool_forks_preloaded_workers']
  why: every protocol worker's first full garbage collection walks the 170,000 preloaded objects and copies their pages
- id: mpc-incremental-u-prev-unchecked
  module: tiltrotor_drake.control.mpc.controller
  function: IncrementalMpc.solve
  original: u_prev.shape != _U_SHAPE
  replacement: u_prev.ndim == 2
  tests: ['tests/test_daqp_c.py::test_step_inputs_are_converted_and_checked_as_before[I]']
  why: a ũ(k−1) of 3 or 5 entries is read past its end by the kernel instead of refused
- id: mpc-kernel-step-u-and-u-error-swapped
  module: tiltrotor_drake.control.mpc.step
  function: KernelStep.__getattr__
  original: |-
    d.update(u=result[0:4], u_error=result[4:8], plan=plan, hard=qp,
             predicted_states=result[8 + nz:].reshape(N, n))
  replacement: |-
    d.update(u=result[4:8], u_error=result[0:4], plan=plan, hard=qp,
             predicted_states=result[8 + nz:].reshape(N, n))
  tests: ['tests/test_speed_paths.py::test_fast_step_solves_the_same_qp_as_cold_daqp_and_clarabel[NI frozen]']
  why: the step made on first access returns ũ(k) as the input to apply and u_r + ũ(k) as the error
- id: qp-osqp-codes-of-0-6
  module: tiltrotor_drake.control.qp
  function: DrakeQpSolver.__init__
  original: self._osqp_status = osqp_status_table() if backend is QpBackend.OSQP else {}
  replacement: self._osqp_status = _OSQP_STATUS_0_6
  tests: ['tests/test_qp.py::test_iteration_limit_is_not_success[QpBackend.OSQP]']
  why: the statuses of Drake's OSQP 1.x read in OSQP 0.6's numbering (an iteration limit is a numerical error "unknown")
- id: terminal-cost-box-always-shipped
  module: tiltrotor_drake.control.terminal_cost.box
  function: design_box
  original: box_covers(DEFAULT_ACCELERATION_BOX, req)
  replacement: 'True'
  tests: ['tests/test_terminal_cost_box.py::test_design_box_keeps_the_shipped_box_when_it_covers']
  why: every trajectory flies the ±0.5 m/s² design, also one that leaves it (the figure eight at 12 s)
- id: terminal-cost-box-without-margin
  module: tiltrotor_drake.control.terminal_cost.box
  function: reference_box
  original: half = float(peak) + max(BOX_RELATIVE_MARGIN * float(peak), BOX_MINIMUM_MARGIN)
  replacement: half = float(peak)
  tests: ['tests/test_terminal_cost_box.py::test_reference_box_is_symmetric_with_its_margin_and_rounded_up']
  why: the design box ends at the sampled peak (no margin; a planar trajectory gets a zero-width z box)
- id: terminal-cost-box-given-ignored
  module: tiltrotor_drake.experiments.diagram_config
  function: terminal_cost_box
  original: c.terminal_cost_box is None
  replacement: 'True'
  tests: ['tests/test_terminal_cost_box.py::test_a_given_box_is_used_and_warns_when_the_reference_leaves_it']
  why: controller.terminal_cost_box is accepted and ignored
- id: terminal-cost-box-not-flown
  module: tiltrotor_drake.systems.closed_loop
  function: MakeController
  original: |-
    mpc.make_mpc(design.mpc_design(c.kind, c.terminal_cost, c.acceleration_box),
                                        MakeMpcSettings(config))
  replacement: |-
    mpc.make_mpc(design.mpc_design(c.kind, c.terminal_cost),
                                        MakeMpcSettings(config))
  tests: ['tests/test_terminal_cost_box.py::test_a_new_box_is_solved_cached_and_recorded']
  why: the controller flies the ±0.5 m/s² design while the run records the trajectory's box
- id: vehicle-triangle-inequality-never-fails
  module: tiltrotor_drake.model.params
  function: implausible_inertias
  original: moments[2] > moments[0] + moments[1] + tolerance * moments[2]
  replacement: moments[2] > moments[0] + moments[1] + moments[2]
  tests: ['tests/test_params.py::test_implausible_inertias_are_named_and_warned_in_one_line']
  why: an inertia that no rigid body can have is accepted silently
- id: vehicle-sdf-twin-without-carriers
  module: tiltrotor_drake.systems.multibody
  function: AddTiltrotorSdfToPlant
  original: link.mass > 0.0
  replacement: link.mass > 1e9
  tests: ['tests/test_multibody.py::test_parsed_sdf_twin_equals_euler_lagrange']
  why: the twin parsed from an SDF has the parser's zero masses instead of the vehicle's
- id: vehicle-block-ignored-by-the-controllers
  module: tiltrotor_drake.experiments.scenarios.scenario
  function: Scenario.nominal_params
  original: return self.vehicle.params()
  replacement: return TiltrotorParams()
  tests: ['tests/test_vehicle.py::test_the_nominal_design_follows_the_vehicle']
  why: the controllers keep Table 1's model whatever the scenario's vehicle
- id: arena-check-lower-side-ignored
  module: tiltrotor_drake.experiments.scenarios.arena
  function: ArenaConfig.check_reference
  original: (lower - position[:, i], "below", lower)
  replacement: (lower - position[:, i] - 1e9, "below", lower)
  tests: ['tests/test_scenarios.py::test_the_arena_check_names_axis_time_and_bound']
  why: a reference below an axis's lower bound loads silently
- id: face-velocity-heading-rate-sign
  module: tiltrotor_drake.model.trajectory_heading
  function: velocity_heading
  original: n = vx * ay - vy * ax
  replacement: n = vy * ax - vx * ay
  tests: ['tests/test_trajectory_headings.py::test_face_velocity_rates_are_those_of_the_heading']
  why: the heading rate turns the wrong way round
- id: face-velocity-heading-not-unwrapped
  module: tiltrotor_drake.model.trajectory_heading
  function: nearest_branch
  original: return raw + TWO_PI * np.round((guess - raw) / TWO_PI)
  replacement: return raw + 0.0 * np.round((guess - raw) / TWO_PI)
  tests: ['tests/test_trajectory_headings.py::test_lemniscate_heading_runs_through_pi_without_a_jump']
  why: the heading jumps by 2π where the direction of travel crosses ±π
- id: fly-through-ends-not-at-rest
  module: tiltrotor_drake.model.trajectories
  function: _rest_spline
  original: ends = [(1, zero), (2, zero)]
  replacement: ends = [(3, zero), (4, zero)]
  tests: ['tests/test_trajectory_headings.py::test_fly_through_starts_and_ends_at_rest_and_never_stops_between']
  why: the fly-through path starts and ends moving
- id: initial-yaw-ignored
  module: tiltrotor_drake.systems.closed_loop
  function: InitialState
  original: x0[5], x0[15] = ini.yaw, ini.yaw_rate
  replacement: x0[15] = ini.yaw_rate
  tests: ['tests/test_scenarios.py::test_initial_yaw_and_rate_set_the_initial_state']
  why: initial.yaw is dropped and the run starts with a heading error

# Surviving mutmut mutants that are equivalent to the original code (no behaviour can tell them apart),
# one entry each: module, mutant id (mutmut's name without the module), the mutated code, why.
# An entry matches only while the mutant's id and mutated code are unchanged (tests/mutmut/run.py).
# Add entries with `python -m tests.mutmut.record WORKDIR MODULE MUTANT "reason"`.
- module: tiltrotor_drake/experiments/metrics.py
  mutant: x_cable_metrics__mutmut_5
  change: tension = frame["cable_tension"].to_numpy(dtype=None)
  reason: 'the columns are float already (the frame''s contract): to_numpy without dtype=float returns the same values'
- module: tiltrotor_drake/experiments/metrics.py
  mutant: x_cable_slack_warning__mutmut_5
  change: tension = frame["cable_tension"].to_numpy(dtype=None)
  reason: 'the columns are float already (the frame''s contract): to_numpy without dtype=float returns the same values'
- module: tiltrotor_drake/experiments/metrics.py
  mutant: x_commanded_input_violations__mutmut_7
  change: u = frame[columns].to_numpy(dtype=None)
  reason: 'the columns are float already (the frame''s contract): to_numpy without dtype=float returns the same values'
- module: tiltrotor_drake/experiments/metrics.py
  mutant: x_load_swing__mutmut_35
  change: '"max_load_angle_rad": float(np.arccos(np.clip(np.cos(g1) * np.cos(g2), None, 1)).max(initial=0.0)),'
  reason: '|cos g1 * cos g2| <= 1 exactly in floating point, so the clip to [-1, 1] (or a wider or one-sided one) changes nothing'
- module: tiltrotor_drake/experiments/metrics.py
  mutant: x_load_swing__mutmut_36
  change: '"max_load_angle_rad": float(np.arccos(np.clip(np.cos(g1) * np.cos(g2), -1, None)).max(initial=0.0)),'
  reason: '|cos g1 * cos g2| <= 1 exactly in floating point, so the clip to [-1, 1] (or a wider or one-sided one) changes nothing'
- module: tiltrotor_drake/experiments/metrics.py
  mutant: x_load_swing__mutmut_44
  change: '"max_load_angle_rad": float(np.arccos(np.clip(np.cos(g1) * np.cos(g2), -2, 1)).max(initial=0.0)),'
  reason: '|cos g1 * cos g2| <= 1 exactly in floating point, so the clip to [-1, 1] (or a wider or one-sided one) changes nothing'
- module: tiltrotor_drake/experiments/metrics.py
  mutant: x_load_swing__mutmut_45
  change: '"max_load_angle_rad": float(np.arccos(np.clip(np.cos(g1) * np.cos(g2), -1, 2)).max(initial=0.0)),'
  reason: '|cos g1 * cos g2| <= 1 exactly in floating point, so the clip to [-1, 1] (or a wider or one-sided one) changes nothing'
- module: tiltrotor_drake/experiments/metrics.py
  mutant: x_solver_stats__mutmut_26
  change: levels = frame["fallback_level"].dropna().to_numpy().astype(None)
  reason: 'the levels and statuses are compared with integers: as floats they give the same counts'
- module: tiltrotor_drake/experiments/metrics.py
  mutant: x_solver_stats__mutmut_66
  change: status = frame["qp_status"].dropna().to_numpy().astype(None)
  reason: 'the levels and statuses are compared with integers: as floats they give the same counts'
- module: tiltrotor_drake/sensing/estimation.py
  mutant: xǁLinearVehicleModelǁbuild__mutmut_22
  change: Qc[nq:nx, nq:nx] = np.diag(np.asarray(acceleration_psd, dtype=float) / np.ones(nq))
  reason: 'dividing by np.ones(nq) is multiplying by it: both leave the PSDs unchanged'
- module: tiltrotor_drake/sensing/estimation.py
  mutant: xǁLinearVehicleModelǁbuild__mutmut_24
  change: Qc[nq:nx, nq:nx] = np.diag(np.asarray(acceleration_psd, dtype=None) * np.ones(nq))
  reason: np.asarray without dtype=float keeps float data float, and the float arithmetic that follows promotes integer data to the same values
- module: tiltrotor_drake/sensing/estimation.py
  mutant: xǁLinearVehicleModelǁbuild__mutmut_26
  change: Qc[nq:nx, nq:nx] = np.diag(np.asarray(acceleration_psd, ) * np.ones(nq))
  reason: np.asarray without dtype=float keeps float data float, and the float arithmetic that follows promotes integer data to the same values
- module: tiltrotor_drake/sensing/estimation.py
  mutant: xǁLinearVehicleModelǁbuild__mutmut_30
  change: Qc[nx:, nx:] = np.diag(np.asarray(disturbance_walk, dtype=float) ** 2 / np.ones(nq))
  reason: 'dividing by np.ones(nq) is multiplying by it: both leave the squared walks unchanged'
- module: tiltrotor_drake/sensing/estimation.py
  mutant: xǁLinearVehicleModelǁbuild__mutmut_33
  change: Qc[nx:, nx:] = np.diag(np.asarray(disturbance_walk, dtype=None) ** 2 * np.ones(nq))
  reason: np.asarray without dtype=float keeps float data float, and the float arithmetic that follows promotes integer data to the same values
- module: tiltrotor_drake/sensing/estimation.py
  mutant: xǁLinearVehicleModelǁbuild__mutmut_35
  change: Qc[nx:, nx:] = np.diag(np.asarray(disturbance_walk, ) ** 2 * np.ones(nq))
  reason: np.asarray without dtype=float keeps float data float, and the float arithmetic that follows promotes integer data to the same values
- module: tiltrotor_drake/sensing/estimation.py
  mutant: xǁLinearVehicleModelǁpredict__mutmut_13
  change: return kalman_predict(z, P, self.Phi, self.Gamma @ (np.asarray(u, dtype=None) - self.u_star), self.Q)
  reason: np.asarray without dtype=float keeps float data float, and the float arithmetic that follows promotes integer data to the same values
- module: tiltrotor_drake/sensing/estimation.py
  mutant: xǁLinearVehicleModelǁpredict__mutmut_15
  change: return kalman_predict(z, P, self.Phi, self.Gamma @ (np.asarray(u, ) - self.u_star), self.Q)
  reason: np.asarray without dtype=float keeps float data float, and the float arithmetic that follows promotes integer data to the same values
- module: tiltrotor_drake/sensing/estimation.py
  mutant: xǁStateEstimatorSettingsǁ__post_init____mutmut_40
  change: v = np.asarray(getattr(self, name), dtype=None)
  reason: np.asarray without dtype=float keeps float data float, and the float arithmetic that follows promotes integer data to the same values
- module: tiltrotor_drake/sensing/estimation.py
  mutant: xǁStateEstimatorSettingsǁ__post_init____mutmut_42
  change: v = np.asarray(getattr(self, name), )
  reason: np.asarray without dtype=float keeps float data float, and the float arithmetic that follows promotes integer data to the same values
- module: tiltrotor_drake/sensing/estimation.py
  mutant: xǁStateEstimatorǁ_initial_kf__mutmut_29
  change: z[_ATTITUDE_RATE] = euler_rates(meas.imu[:4], meas.imu[3:6])
  reason: 'euler_rates reads only eta[0] and eta[1]: a longer slice gives the same rates'
- module: tiltrotor_drake/sensing/estimation.py
  mutant: xǁStateEstimatorǁ_initial_kf__mutmut_7
  change: z[_POSITION], var[_POSITION] = meas.position[:3] + xs[_POSITION], s.position_std**2
  reason: x* is the hover state at the origin (LinearVehicleModel.build stores equilibrium.state()), so xs[_POSITION] is 0 and adding it equals subtracting it
- module: tiltrotor_drake/sensing/estimation.py
  mutant: xǁStateEstimatorǁinitial_memory__mutmut_3
  change: m[_M_COUNTS] = None
  reason: 'the counts of the initial memory are never compared: the first step initializes from every sensor and overwrites them'
- module: tiltrotor_drake/sensing/estimation.py
  mutant: xǁStateEstimatorǁinitial_memory__mutmut_4
  change: m[_M_COUNTS] = +2.0
  reason: 'the counts of the initial memory are never compared: the first step initializes from every sensor and overwrites them'
- module: tiltrotor_drake/sensing/estimation.py
  mutant: xǁStateEstimatorǁinitial_memory__mutmut_5
  change: m[_M_COUNTS] = -3.0
  reason: 'the counts of the initial memory are never compared: the first step initializes from every sensor and overwrites them'
- module: tiltrotor_drake/sensing/estimation.py
  mutant: xǁStateEstimatorǁstep__mutmut_4
  change: m = np.array(memory, dtype=None)
  reason: np.array without dtype=float copies the float memory vector as float all the same
- module: tiltrotor_drake/sensing/estimation.py
  mutant: xǁStateEstimatorǁstep__mutmut_6
  change: m = np.array(memory, )
  reason: np.array without dtype=float copies the float memory vector as float all the same
- module: tiltrotor_drake/sensing/link.py
  mutant: x_packet_fate__mutmut_11
  change: draw = np.random.default_rng(with_high_seed_bits([int(seed) & 0xFFFFFFFF, 100 - int(stream), int(k)], seed)).random(3)
  reason: any injective map of the stream id keeps the (seed, stream, k) streams distinct; the link streams 0 and 1 stay clear of the sensor ids 1-5
- module: tiltrotor_drake/sensing/link.py
  mutant: x_packet_fate__mutmut_12
  change: draw = np.random.default_rng(with_high_seed_bits([int(seed) & 0xFFFFFFFF, 101 + int(stream), int(k)], seed)).random(3)
  reason: any injective map of the stream id keeps the (seed, stream, k) streams distinct; the link streams 0 and 1 stay clear of the sensor ids 1-5
- module: tiltrotor_drake/sensing/link.py
  mutant: x_packet_fate__mutmut_15
  change: draw = np.random.default_rng(with_high_seed_bits([int(seed) & 0xFFFFFFFF, 100 + int(stream), int(k)], seed)).random(4)
  reason: 'random(4)[:3] equals random(3): the generator yields its doubles one by one, the fourth is unused'
- module: tiltrotor_drake/sensing/link.py
  mutant: x_packet_fate__mutmut_23
  change: bad = bool(draw[0] <= to_bad) if not bad else not bool(draw[0] < to_good)
  reason: 'draw[0] is a continuous U(0,1) draw: ''<='' and ''<'' differ only on a set of probability zero'
- module: tiltrotor_drake/sensing/link.py
  mutant: x_packet_fate__mutmut_28
  change: bad = bool(draw[0] < to_bad) if not bad else not bool(draw[0] <= to_good)
  reason: 'draw[0] is a continuous U(0,1) draw: ''<='' and ''<'' differ only on a set of probability zero'
- module: tiltrotor_drake/sensing/link.py
  mutant: x_packet_fate__mutmut_33
  change: lost = bool(draw[0] <= settings.loss_probability)
  reason: 'draw[0] is a continuous U(0,1) draw: ''<='' and ''<'' differ only on a set of probability zero'
- module: tiltrotor_drake/sensing/link.py
  mutant: x_packet_fate__mutmut_38
  change: delay = settings.latency + settings.jitter * float(draw[2])
  reason: 'draw[2] is unused otherwise and, like draw[1], a U(0,1) draw independent of draw[0]: same delay law'
- module: tiltrotor_drake/sensing/sensors.py
  mutant: x_lowpass_gain__mutmut_1
  change: return 1.0 if (math.isinf(cutoff_hz)) and False else 1.0 - math.exp(-2.0 * math.pi * cutoff_hz * dt)
  reason: dt = 1/rate_hz > 0, so for an infinite cut-off 1 - exp(-2*pi*inf*dt) is exactly 1.0 as well
- module: tiltrotor_drake/sensing/sensors.py
  mutant: x_next_sample__mutmut_17
  change: last = np.zeros(2) if previous is None else previous[2:5]
  reason: 'the encoders'' previous sample has 4 entries (angles, velocities, no index): previous[2:5] is previous[2:4]'
- module: tiltrotor_drake/sensing/sensors.py
  mutant: x_quantize__mutmut_3
  change: v = np.asarray(value, dtype=None)
  reason: the sensors quantize float states; np.asarray without dtype keeps them float (and v / resolution promotes integers)
- module: tiltrotor_drake/sensing/sensors.py
  mutant: x_quantize__mutmut_5
  change: v = np.asarray(value, )
  reason: the sensors quantize float states; np.asarray without dtype keeps them float (and v / resolution promotes integers)
- module: tiltrotor_drake/sensing/sensors.py
  mutant: xǁCameraModelǁexact_rate__mutmut_2
  change: return x[18:21]
  reason: 'the state has 20 entries: x[18:21] is x[18:20]'
- module: tiltrotor_drake/sensing/sensors.py
  mutant: xǁCameraModelǁvalue__mutmut_2
  change: pixels = camera_pixels(x[8:10], self.focal_px) - self.noise_px * rng.normal(0.0, 1.0, 2)
  reason: 'the centroid noise is N(0, noise_px²) per axis: subtracting it instead of adding it draws from the same distribution'
- module: tiltrotor_drake/sensing/sensors.py
  mutant: xǁCameraModelǁvalue__mutmut_8
  change: pixels = camera_pixels(x[8:11], self.focal_px) + self.noise_px * rng.normal(0.0, 1.0, 2)
  reason: 'camera_pixels reads only gamma[0] and gamma[1]: a longer slice gives the same pixels'
- module: tiltrotor_drake/sensing/sensors.py
  mutant: xǁEncoderModelǁfiltered_velocity__mutmut_2
  change: reading = x[16:18] - self.velocity_std * rng.normal(0.0, 1.0, 2)
  reason: 'the velocity noise is N(0, velocity_std²): subtracting it instead of adding it draws from the same distribution'
- module: tiltrotor_drake/sensing/sensors.py
  mutant: xǁImuModelǁvalue__mutmut_17
  change: W = np.array(dynamics.euler_rate_matrix(eta[0], eta[1], dynamics.trig_for(None)), dtype=float)
  reason: 'trig_for only picks the scalar type''s sin/cos: for a float state numpy''s and math''s give the same values'
- module: tiltrotor_drake/sensing/sensors.py
  mutant: xǁImuModelǁvalue__mutmut_19
  change: W = np.array(dynamics.euler_rate_matrix(eta[0], eta[1], dynamics.trig_for(float(eta[1]))), dtype=float)
  reason: 'trig_for only picks the scalar type''s sin/cos: for a float state numpy''s and math''s give the same values'
- module: tiltrotor_drake/sensing/sensors.py
  mutant: xǁImuModelǁvalue__mutmut_34
  change: return np.concatenate([eta - self.attitude_std * noise[:3], omega + bias + self.gyro_std * noise[3:]])
  reason: 'the noise is N(0, std²) per channel: subtracting it instead of adding it draws from the same distribution'
- module: tiltrotor_drake/sensing/sensors.py
  mutant: xǁImuModelǁvalue__mutmut_37
  change: return np.concatenate([eta + self.attitude_std * noise[:3], omega + bias - self.gyro_std * noise[3:]])
  reason: 'the noise is N(0, std²) per channel: subtracting it instead of adding it draws from the same distribution'
- module: tiltrotor_drake/sensing/sensors.py
  mutant: xǁMotionCaptureModelǁvalue__mutmut_1
  change: return x[0:3] - self.noise_std * rng.normal(0.0, 1.0, 3)
  reason: 'the noise is N(0, std²) per channel: subtracting it instead of adding it draws from the same distribution'
- module: tiltrotor_drake/sensing/sensors.py
  mutant: xǁSonarModelǁvalue__mutmut_2
  change: z = x[2] - self.noise_std * rng.normal()
  reason: 'the noise is N(0, std²) per channel: subtracting it instead of adding it draws from the same distribution'
- module: tiltrotor_drake/sensing/estimation.py
  mutant: x_euler_rates__mutmut_25
  change: return np.linalg.solve(W, np.asarray(omega, ))
  reason: 'np.linalg.solve promotes any numeric omega to float: without dtype=float the rates are the same'
- module: tiltrotor_drake/experiments/sweep.py
  mutant: x_cli_main__mutmut_8
  change: parser = ArgumentParser(prog="tiltrotor sweep", description="XXMonte-Carlo sweep on DaskXX")
  reason: 'the help text''s wording: no behaviour depends on it (the CLI reference is generated from the parser as it is)'
- module: tiltrotor_drake/model/trajectories.py
  mutant: xǁWaypointsǁ_facing_yaw__mutmut_10
  change: 'with np.errstate(invalid="ignore", divide=None):  # the end blends replace the 0/0 at rest'
  reason: 'divide=None leaves the division setting as it is: the blends divide 0 by 0 (an invalid operation, ignored either way), never a nonzero number by zero'

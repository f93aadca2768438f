# Surviving mutmut mutants that are equivalent to the original code (no behaviour can tell them apart),
# one entry each: module, mutant id (mutmut's name without the module), the mutated code, why.
# An entry matches only while the mutant's id and mutated code are unchanged (tests/mutmut/run.py).
- module: tiltrotor_drake/sensing/link.py
  mutant: x_packet_fate__mutmut_11
  change: draw = np.random.default_rng([int(seed) & 0xFFFFFFFF, 100 + int(stream), int(k)]).random(4)
  reason: 'random(4)[:3] equals random(3): the generator yields its doubles one by one, the fourth is unused'
- module: tiltrotor_drake/sensing/link.py
  mutant: x_packet_fate__mutmut_19
  change: bad = bool(draw[0] <= to_bad) if not bad else not bool(draw[0] < to_good)
  reason: 'draw[0] is a continuous U(0,1) draw: ''<='' and ''<'' differ only on a set of probability zero'
- module: tiltrotor_drake/sensing/link.py
  mutant: x_packet_fate__mutmut_24
  change: bad = bool(draw[0] < to_bad) if not bad else not bool(draw[0] <= to_good)
  reason: 'draw[0] is a continuous U(0,1) draw: ''<='' and ''<'' differ only on a set of probability zero'
- module: tiltrotor_drake/sensing/link.py
  mutant: x_packet_fate__mutmut_29
  change: lost = bool(draw[0] <= settings.loss_probability)
  reason: 'draw[0] is a continuous U(0,1) draw: ''<='' and ''<'' differ only on a set of probability zero'
- module: tiltrotor_drake/sensing/link.py
  mutant: x_packet_fate__mutmut_34
  change: delay = settings.latency + settings.jitter * float(draw[2])
  reason: 'draw[2] is unused otherwise and, like draw[1], a U(0,1) draw independent of draw[0]: same delay law'
- module: tiltrotor_drake/sensing/link.py
  mutant: x_packet_fate__mutmut_7
  change: draw = np.random.default_rng([int(seed) & 0xFFFFFFFF, 100 - int(stream), int(k)]).random(3)
  reason: any injective map of the stream id keeps the (seed, stream, k) streams distinct; the link streams 0 and 1 map to 100 and 99, clear of the sensor ids 1-5
- module: tiltrotor_drake/sensing/link.py
  mutant: x_packet_fate__mutmut_8
  change: draw = np.random.default_rng([int(seed) & 0xFFFFFFFF, 101 + int(stream), int(k)]).random(3)
  reason: any injective map of the stream id keeps the (seed, stream, k) streams distinct; the link streams 0 and 1 map to 101 and 102, clear of the sensor ids 1-5

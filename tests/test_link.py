"""The packet link: loss statistics (Bernoulli, Gilbert–Elliott bursts), latency, timeouts,
hold-last-value and the counters."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, Sine

from tiltrotor_drake.experiments.scenarios import chapter5_scenario, scenario_from_dict
from tiltrotor_drake.sensing.link import LinkSettings, LossModel, packet_fate
from tiltrotor_drake.systems.link import Capture, LinkSystem

PERIOD = 0.012


def _fates(settings: LinkSettings, n: int, seed: int = 1):
    bad, out = False, []
    for k in range(n):
        fate = packet_fate(settings, seed, 0, k, bad)
        bad = fate.bad
        out.append(fate)
    return out


def test_bernoulli_loss_rate_matches_the_configured_probability():
    n, p = 20000, 0.2
    lost = np.array([f.lost for f in _fates(LinkSettings(loss_probability=p), n)])
    assert abs(lost.mean() - p) < 4 * np.sqrt(p * (1 - p) / n)
    # Independent packets: P(lost | previous lost) ≈ p.
    assert abs(lost[1:][lost[:-1]].mean() - p) < 0.03


def test_gilbert_elliott_has_the_configured_rate_and_mean_burst_length():
    n, p, L = 40000, 0.1, 4.0
    lost = np.array([f.lost for f in _fates(LinkSettings(loss_probability=p, loss_model=LossModel.GILBERT_ELLIOTT,
                                                           burst_length=L), n)])
    assert abs(lost.mean() - p) < 0.02
    edges = np.flatnonzero(np.diff(np.concatenate([[0], lost.astype(int), [0]])))
    bursts = edges[1::2] - edges[::2]
    assert abs(bursts.mean() - L) < 0.4
    assert abs(lost[1:][lost[:-1]].mean() - (1 - 1 / L)) < 0.03  # strongly correlated, unlike Bernoulli


def _run_link(settings: LinkSettings, duration: float, log_period: float, capture=Capture.AT_SEND, seed: int = 3):
    builder = DiagramBuilder()
    source = builder.AddSystem(Sine(np.array([1.0, 2.0]), np.array([3.0, 5.0]), np.zeros(2)))
    dut = builder.AddSystem(LinkSystem(2, settings, initial=np.array([9.0, 9.0]), capture=capture, seed=seed))
    builder.Connect(source.get_output_port(0), dut.get_link_input_port())
    out = LogVectorOutput(dut.GetOutputPort("output"), builder, log_period)
    counters = LogVectorOutput(dut.GetOutputPort("counters"), builder, log_period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    return out.FindLog(context), counters.FindLog(context), dut, diagram, context


def _sine(t):
    return np.array([np.sin(3.0 * t), 2.0 * np.sin(5.0 * t)])


def test_transparent_link_outputs_its_input_at_every_send_instant():
    log, counters, *_ = _run_link(LinkSettings(period=PERIOD), 0.6, PERIOD)
    t = log.sample_times()
    np.testing.assert_allclose(log.data().T, np.array([_sine(ti) for ti in t]), atol=1e-12)
    assert counters.data()[3, -1] == 0 and counters.data()[1, -1] == counters.data()[0, -1]


def test_lost_packets_hold_the_last_value_and_are_counted_as_timeouts():
    settings = LinkSettings(period=PERIOD, loss_probability=0.4)
    log, counters, dut, *_ = _run_link(settings, 1.2, PERIOD)
    t, y = log.sample_times(), log.data().T
    fates = _fates_for(dut, len(t))
    held = np.array([9.0, 9.0])
    for k, (tk, yk) in enumerate(zip(t, y)):
        if fates[k].received:
            held = _sine(k * PERIOD)
        np.testing.assert_allclose(yk, held, atol=1e-12, err_msg=f"packet {k} at t = {tk}")
    sent, received, lost, timeouts = counters.data()[:, -1]
    n_sent = sum(1 for _ in fates[: int(sent)])
    assert sent == n_sent and lost == sum(f.lost for f in fates[: int(sent)])
    assert timeouts == lost and received == sent - lost
    assert 0.25 < lost / sent < 0.55


def _fates_for(dut: LinkSystem, n: int):
    bad, out = False, []
    for k in range(n):
        fate = packet_fate(dut.settings, dut.seed, dut.stream, k, bad)
        bad = fate.bad
        out.append(fate)
    return out


def test_latency_delays_the_payload_and_late_packets_time_out():
    late = LinkSettings(period=PERIOD, latency=0.002, timeout=0.003)
    log, counters, *_ = _run_link(late, 0.12, 0.0005)
    t, y = log.sample_times(), log.data().T
    for k in range(1, 9):
        before = np.argmin(np.abs(t - (k * PERIOD + 0.0015)))
        after = np.argmin(np.abs(t - (k * PERIOD + 0.0025)))
        np.testing.assert_allclose(y[before], _sine((k - 1) * PERIOD), atol=1e-12)  # still the previous packet
        np.testing.assert_allclose(y[after], _sine(k * PERIOD), atol=1e-12)  # arrived after 2 ms
    too_late = LinkSettings(period=PERIOD, latency=0.004, timeout=0.003)
    log, counters, *_ = _run_link(too_late, 0.12, 0.001)
    np.testing.assert_array_equal(log.data(), 9.0)  # nothing arrives within 3 ms: the initial value is held
    sent, received, lost, timeouts = counters.data()[:, -1]
    assert received == 0 and lost == 0 and timeouts == sent == 10


def test_jitter_spreads_the_delay_uniformly():
    s = LinkSettings(latency=0.001, jitter=0.001, timeout=0.003)
    delays = np.array([f.delay for f in _fates(s, 5000)])
    assert delays.min() >= 0.001 and delays.max() <= 0.002
    assert abs(delays.mean() - 0.0015) < 2e-5


def test_held_capture_sends_what_the_controller_holds_from_the_send_instant():
    from pydrake.systems.primitives import ZeroOrderHold

    builder = DiagramBuilder()
    source = builder.AddSystem(Sine(np.array([1.0]), np.array([3.0]), np.zeros(1)))
    zoh = builder.AddSystem(ZeroOrderHold(PERIOD, 1))
    dut = builder.AddSystem(LinkSystem(1, LinkSettings(period=PERIOD), initial=np.zeros(1), capture=Capture.HELD))
    builder.Connect(source.get_output_port(0), zoh.get_input_port())
    builder.Connect(zoh.get_output_port(), dut.get_link_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_context()
    for k in range(1, 6):
        simulator.AdvanceTo(k * PERIOD + 0.005)
        y = dut.GetOutputPort("output").Eval(dut.GetMyContextFromRoot(context))
        np.testing.assert_allclose(y, zoh.get_output_port().Eval(zoh.GetMyContextFromRoot(context)), atol=1e-15)


@pytest.mark.parametrize("field, value, match", [
    ("loss_probability", 1.0, "loss_probability"),
    ("burst_length", 0.5, "burst_length"),
    ("timeout", 0.012, "timeout"),
])
def test_bad_link_settings_name_the_field(field, value, match):
    with pytest.raises(ValueError, match=match):
        LinkSettings(**{field: value})
    data = chapter5_scenario(duration=1.0).to_dict()
    data["link"] = {"enabled": True, field: value}
    with pytest.raises(ValueError, match=f"link.{match}"):
        scenario_from_dict(data)

"""Behaviour of the packet-link model that mutmut's survivors showed untested: the settings'
validation (each bound and the field it names), the timeout's closed bound, the seed's effect,
and the independence of the loss and delay draws."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tiltrotor_drake.sensing.link import LinkSettings, LossModel, packet_fate


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"period": -0.012, "timeout": 0.0}, "period"),
    ({"period": 0.0, "timeout": 0.0}, "period"),
    ({"period": math.inf}, "period"),
    ({"loss_probability": 1.0}, "loss_probability"),
    ({"burst_length": 0.5}, "burst_length"),
    ({"loss_model": "bernoulli"}, "loss_model"),
    ({"latency": -1e-3}, "latency, jitter"),
    ({"jitter": -1e-3}, "latency, jitter"),
    ({"timeout": 0.012}, "timeout"),
])
def test_invalid_settings_are_refused_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=f"^{field}: "):
        LinkSettings(**kwargs)


def test_the_bounds_of_the_documented_ranges_are_accepted():
    # timeout in [0, period), loss_probability in [0, 1), burst_length >= 1, latency = jitter = 0.
    LinkSettings(timeout=0.0, loss_probability=0.0, burst_length=1.0, latency=0.0, jitter=0.0)


def test_a_packet_arriving_exactly_at_the_timeout_is_received():
    settings = LinkSettings(latency=0.003, jitter=0.0, timeout=0.003)
    fate = packet_fate(settings, seed=0, stream=0, k=0, bad=False)
    assert fate.delay == 0.003 and fate.received


def _lost(settings: LinkSettings, seed: int, n: int = 400) -> np.ndarray:
    bad, out = False, []
    for k in range(n):
        fate = packet_fate(settings, seed, 0, k, bad)
        bad = fate.bad
        out.append(fate.lost)
    return np.array(out)


def test_different_seeds_give_different_loss_patterns():
    settings = LinkSettings(loss_probability=0.5)
    patterns = {tuple(_lost(settings, seed)) for seed in (1, 2, 3, 12345)}
    assert len(patterns) == 4


@pytest.mark.parametrize("model", [LossModel.BERNOULLI, LossModel.GILBERT_ELLIOTT])
def test_the_delay_is_independent_of_the_loss(model):
    """delay = latency + jitter·U(0, 1) with U drawn independently of the loss: the mean of U over
    the lost packets and over the others is 1/2 (to a few standard errors of a uniform draw)."""
    settings = LinkSettings(loss_probability=0.3, loss_model=model, burst_length=3.0, jitter=1e-3)
    bad, lost, u = False, [], []
    for k in range(12000):
        fate = packet_fate(settings, 7, 0, k, bad)
        bad = fate.bad
        lost.append(fate.lost)
        u.append(fate.delay / settings.jitter)
    lost, u = np.array(lost), np.array(u)
    for group in (u[lost], u[~lost]):
        assert abs(group.mean() - 0.5) < 5 * math.sqrt(1 / 12 / group.size)

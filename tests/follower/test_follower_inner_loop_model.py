"""InnerLoopModel: delay + first-order lag, exact propagation and prediction."""

import math

import numpy as np
import pytest

from companion.follower.inner_loop_model import InnerLoopModel


def brute_force(commands, dt, tau, delay, t_end, h=1e-5):
    """Fine Euler simulation of tau a' = u(t - delay) - a, p'' = a (one axis)."""
    a = v = p = 0.0
    t = 0.0
    while t < t_end - 1e-12:
        k = int(math.floor((t - delay) / dt + 1e-9))
        u = commands[k] if 0 <= k < len(commands) else 0.0
        a += h * (u - a) / tau
        v += h * a
        p += h * v
        t += h
    return p, v, a


def test_propagation_and_prediction_match_a_fine_simulation():
    rng = np.random.default_rng(0)
    dt, tau, delay = 0.02, 0.1, 0.03
    cmds = rng.uniform(-2, 2, size=12).tolist()
    model = InnerLoopModel((tau, tau, tau, tau), delay)
    p = v = 0.0
    for k, u in enumerate(cmds):
        model.push((u, 0.0, 0.0, 0.0))
        if k < len(cmds) - 1:
            # Measured state: from the brute force at the next tick.
            model.advance(dt)
    t_now = (len(cmds) - 1) * dt
    p, v, a = brute_force(cmds, dt, tau, delay, t_now)
    assert model.state[0] == pytest.approx(a, abs=1e-4)
    horizon = 0.045
    ph, vh, ah = model.predict((p, 0, 0), (v, 0, 0), horizon)
    # The future beyond the last command repeats it, as the model assumes.
    p2, v2, a2 = brute_force(cmds + [cmds[-1]] * 5, dt, tau, delay, t_now + horizon)
    assert ph[0] == pytest.approx(p2, abs=1e-5)
    assert vh[0] == pytest.approx(v2, abs=1e-4)
    assert ah[0] == pytest.approx(a2, abs=1e-4)


def test_zero_lag_and_delay_is_immediate():
    model = InnerLoopModel((0.0, 0.0, 0.0, 0.0), 0.0)
    model.push((1.0, 2.0, 3.0, 0.5))
    assert model.state == [0.0, 0.0, 0.0, 0.0]
    model.advance(0.01)
    assert model.state == [1.0, 2.0, 3.0, 0.5]
    p, v, a = model.predict((0, 0, 0), (0, 0, 0), 1.0)
    assert p == pytest.approx((0.5, 1.0, 1.5)) and a == (1.0, 2.0, 3.0)


def test_bad_parameters():
    with pytest.raises(ValueError):
        InnerLoopModel((0.1, 0.1, 0.1), 0.02)
    with pytest.raises(ValueError):
        InnerLoopModel((0.1, math.nan, 0.1, 0.1), 0.02)
    with pytest.raises(ValueError):
        InnerLoopModel((0.1, 0.1, 0.1, 0.1), -1.0)

"""In-flight identification of the inner loop (issue 11 item 4) on the lagged point mass."""

import math

import numpy as np
import pytest

from companion.config import FollowerConfig
from companion.follower import Follower
from testkit.closed_loop import fly, thesis_test2_waypoints
from companion.follower.identification import (
    Identified,
    InnerLoopAdaptation,
    InnerLoopIdentifier,
)
from testkit.point_mass import LaggedPointMass

DT = 0.02


def fly_for(seconds, cfg, lag, delay, drag=0.0):
    start, wps = thesis_test2_waypoints(count=60)
    veh = LaggedPointMass(position=start, tau_direction=lag, delay=delay, drag=drag)
    fol = Follower(cfg)
    fol.extend(wps)
    for k in range(int(round(seconds / DT))):
        cmd = fol.tick(0.0 if k == 0 else DT, veh.position.tolist(), veh.velocity.tolist())
        veh.command(cmd.quaternion, cmd.thrust)
        veh.step(DT)
    return fol


@pytest.mark.parametrize("lag", [0.05, 0.10, 0.20])
@pytest.mark.parametrize("delay", [0.0, 0.02, 0.04])
def test_identified_values_land_near_the_truth_within_20_s(lag, delay):
    fol = fly_for(20.0, FollowerConfig(identify=True), lag, delay)
    tau, tau_thrust, d, identified = fol.inner_loop
    assert fol.adaptation.last.confident  # (identified stays False where 0.1 s / 20 ms is right)
    assert identified or (lag, delay) == (0.1, 0.02)
    assert abs(tau - lag) <= 0.3 * lag
    assert abs(d - delay) <= 0.01 + 1e-9  # the bank's resolution
    assert tau_thrust == 0.05  # not excited enough in level flight: the configured value stays
    # The law and the model use what is in use.
    assert fol.model.taus == (tau, tau, tau_thrust, tau_thrust) and fol.model.delay == d
    assert fol.law.lag == (tau, tau, tau_thrust)


def test_identification_with_drag():
    fol = fly_for(20.0, FollowerConfig(identify=True), 0.2, 0.02, drag=1.0)
    tau, _, d, identified = fol.inner_loop
    assert identified and abs(tau - 0.2) <= 0.3 * 0.2 and abs(d - 0.02) <= 0.01 + 1e-9


def test_identify_off_keeps_the_configured_model():
    cfg = FollowerConfig(identify=False)
    fol = fly_for(10.0, cfg, 0.2, 0.04)
    assert fol.inner_loop == (0.1, 0.05, 0.02, False) and fol.adaptation is None
    assert Follower(FollowerConfig.thesis_law()).adaptation is None


@pytest.mark.parametrize("lag, delay", [(0.1, 0.0), (0.1, 0.04), (0.2, 0.0), (0.2, 0.04)])
def test_tracking_with_identification_is_as_good_as_the_right_fixed_model(lag, delay):
    start, wps = thesis_test2_waypoints()
    on = fly(start, wps, FollowerConfig(identify=True),
             vehicle=LaggedPointMass(position=start, tau_direction=lag, delay=delay))
    right = fly(start, wps, FollowerConfig(identify=False, inner_loop_tau_s=lag,
                                           command_delay_s=delay),
                vehicle=LaggedPointMass(position=start, tau_direction=lag, delay=delay))
    assert on.rmse <= 1.2 * right.rmse


@pytest.mark.parametrize("lag", [0.05, 0.2])
def test_identification_never_makes_tracking_worse(lag):
    start, wps = thesis_test2_waypoints()
    runs = [
        fly(start, wps, FollowerConfig(identify=ident),
            vehicle=LaggedPointMass(position=start, tau_direction=lag))
        for ident in (True, False)
    ]
    assert runs[0].rmse <= runs[1].rmse * 1.001


def test_the_identifier_alone_on_a_simulated_lag():
    """Commands through a known 0.08 s lag with a 30 ms delay: the estimate finds them."""
    rng = np.random.default_rng(4)
    idn = InnerLoopIdentifier()
    tau, delay, h = 0.08, 0.03, 0.001
    f = [0.0, 0.0, 0.0]
    v = [0.0, 0.0, 0.0]
    cmds = []  # (t, u)
    u = (0.0, 0.0, 0.0)
    t = 0.0
    for k in range(1500):
        if k % 15 == 0:
            u = tuple(rng.normal(0.0, 1.0, 3))
        idn.observe(t, v)
        idn.command(t, u)
        cmds.append((t, u))
        for _ in range(int(round(DT / h))):  # the true vehicle, fine steps
            act = next((c for tc, c in reversed(cmds) if tc <= t - delay + 1e-12), (0.0, 0.0, 0.0))
            for i in range(3):
                f[i] += (act[i] - f[i]) * (1.0 - math.exp(-h / tau))
                v[i] += f[i] * h
            t += h
    est = idn.estimate()
    assert est.confident and est.thrust_confident
    assert est.tau_attitude == pytest.approx(tau, rel=0.15)
    assert est.tau_thrust == pytest.approx(tau, rel=0.15)
    assert abs(est.delay - delay) <= 0.01 + 1e-9


class ScriptedIdentifier:
    """Stands in for InnerLoopIdentifier: estimate() returns the next scripted value."""

    def __init__(self, script):
        self.script = list(script)

    def reset(self):
        pass

    def restart(self):
        pass

    def observe(self, t, v, k, usable=True):
        pass

    def command(self, t, u):
        pass

    def estimate(self):
        return self.script.pop(0)

    def score_ratio(self, delay):
        return 0.5


def est(tau, delay, confident=True, tau_thrust=0.05, thrust_confident=False):
    return Identified(tau, tau_thrust, delay, confident, thrust_confident, 0.01, 0.5, 0.5)


def test_adaptation_switches_with_hysteresis():
    script = [
        est(0.11, 0.02),  # 10 %: kept
        est(0.11, 0.02),
        est(0.2, 0.04, confident=False),
        est(0.2, 0.04),  # first confident read
        est(0.2, 0.04, tau_thrust=0.2),  # second: switch (the thrust lag is not confident)
        est(0.21, 0.04, tau_thrust=0.2, thrust_confident=True),  # 5 %: kept; thrust: switch
    ]
    ad = InnerLoopAdaptation(0.1, 0.05, 0.02, ScriptedIdentifier(script), check_every=1,
                             confirmations=2)
    changes = [ad.observe(0.0, (0.0, 0.0, 0.0), 0.0) for _ in range(6)]
    assert changes == [False, False, False, False, True, True]
    assert ad.in_use == (0.2, 0.2, 0.04) and ad.identified
    ad.reset()
    assert ad.in_use == (0.1, 0.05, 0.02) and not ad.identified

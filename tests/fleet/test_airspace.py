"""The fleet's separation outside the survey (issue 18, sixth pass): members on the in-memory
bus, each with its ``FleetAirspace``, on a simulated clock. The take-off is sequenced (one home
for all: member 1 first, the next only once the one before has left its column), a transit leg
turns away from a member in the way, a landing waits until no member is within the clearance."""

import dataclasses

import numpy as np

from companion.fleet.airspace import FLAG_CLAIM, FLAG_GROUNDED, FleetAirspace
from companion.fleet.bus import MemoryHub
from companion.fleet.node import FleetNode
from companion.fleet.separation import segment_distances
from companion.fleet.settings import FleetConfig
from companion.maps import GaussianMixture

GM = GaussianMixture.from_std([1.0], [[0.0, 0.0]], [[3.0, 3.0]], bounds=(-30, 30, -30, 30))
CFG = FleetConfig(publish_rate_hz=10.0, start_settle_s=0.5)


def _fleet(ids, hub=None):
    hub = hub or MemoryHub()
    nodes = {k: FleetNode(dataclasses.replace(CFG, vehicle_id=k), hub.connect(str(k)), GM) for k in ids}
    air = {k: FleetAirspace(n, min_separation_m=2.0, separation_buffer_m=0.5) for k, n in nodes.items()}
    return hub, nodes, air


def _step(nodes, t):
    for n in nodes.values():
        n.step(t)


def test_one_home_take_off_is_sequenced_by_id_and_waits_for_the_column_to_clear():
    _, nodes, air = _fleet((1, 2, 3))
    pos = {k: np.array([0.0, 0.0, -0.05]) for k in nodes}  # one home: every member in every column
    went, t = {}, 0.0
    for i in range(400):
        t = 0.05 * i
        _step(nodes, t)
        for k in nodes:
            if k not in went:
                air[k].locate(pos[k])
                if air[k].takeoff(pos[k]) is None:
                    went[k] = t
            else:  # airborne: climb 1 m/s to its layer, then away north at 0.7 m/s
                p = pos[k]
                p[2] = max(p[2] - 0.05, -(1.0 + 2.0 * (k - 1)))
                if p[2] <= -(1.0 + 2.0 * (k - 1)):
                    p[0] += 0.035
                air[k].locate(p)
        if 2 in went and 3 in went and 1 in went:
            break
    assert sorted(went, key=went.get) == [1, 2, 3]  # by id
    # each went only once the one before had left the column (clearance 2.5 m, from its last message)
    for k in (2, 3):
        n_before = -1.0 - 2.0 * (k - 2)  # the one before's layer
        climb = abs(n_before) / 1.0
        away = (went[k] - went[k - 1] - climb) * 0.7
        assert away >= 2.5 - 0.1, (k, went)
    assert went[1] < 1.5  # the first waited only to hear the fleet and to claim its column


def test_a_claim_of_a_lower_id_wins_over_one_made_at_the_same_moment():
    hub = MemoryHub()
    _, nodes, air = _fleet((2,), hub)
    here = np.array([0.0, 0.0, -0.05])
    for i in range(12):  # member 2 alone: settled, claims its column
        _step(nodes, 0.05 * i)
        why = air[2].takeoff(here)
    assert why == "claiming the column" and nodes[2].located[1] & FLAG_CLAIM
    n1 = FleetNode(dataclasses.replace(CFG, vehicle_id=1), hub.connect("1"), GM)  # member 1 appears, same place
    a1 = FleetAirspace(n1, min_separation_m=2.0, separation_buffer_m=0.5)
    nodes[1], air[1] = n1, a1
    n1.step(0.55)
    a1.locate(here)
    n1.step(0.65)
    nodes[2].step(0.65)
    assert "member 1" in air[2].takeoff(here)  # member 2 drops its claim
    assert nodes[2].located[1] & FLAG_GROUNDED and not nodes[2].located[1] & FLAG_CLAIM
    got = None
    for i in range(14, 60):
        _step(nodes, 0.05 * i)
        got = a1.takeoff(here)
        if got is None:
            break
    assert got is None  # member 1 goes
    n1.step(3.1)  # its next message: airborne
    nodes[2].step(3.1)
    assert "member 1 airborne in the column" in air[2].takeoff(here)


def test_a_transit_leg_turns_away_from_a_member_in_the_way():
    _, nodes, air = _fleet((1, 2))
    air[1].set_stage("airborne")
    air[2].set_stage("airborne")
    air[2].locate((0.0, 4.0, -3.0))  # hovering on member 1's way east
    air[1].locate((0.0, 0.0, -1.0))
    _step(nodes, 0.0)
    _step(nodes, 0.2)
    a = np.array([0.0, 1.0])
    np.testing.assert_allclose(air[1].leg((0.0, 0.0), (0.0, 10.0)), a)  # clear so far: straight, 1 m
    leg = air[1].leg(a, (0.0, 10.0))  # straight on would end 2 m from member 2
    assert np.hypot(*(leg - a)) <= 1.0 + 1e-9
    assert not np.allclose(leg, (0.0, 2.0))  # turned
    assert float(segment_distances(a, leg, [(0.0, 4.0)])[0]) >= 2.5 - 1e-6
    # far from it the leg goes straight (at most 1 m)
    np.testing.assert_allclose(air[1].leg((0.0, -10.0), (0.0, -20.0)), (0.0, -11.0))
    # a member alone: nothing in the way
    _, solo, solo_air = _fleet((5,))
    _step(solo, 0.0)
    np.testing.assert_allclose(solo_air[5].leg((0.0, 0.0), (0.0, 0.5)), (0.0, 0.5))


def test_a_landing_waits_until_no_member_is_within_the_clearance():
    _, nodes, air = _fleet((1, 2))
    for a in air.values():
        a.set_stage("airborne")
    me = np.array([0.0, 0.0, -3.0])
    air[1].locate((1.5, 0.0, -1.0))  # member 1 below, 1.5 m away: member 2 must not descend
    air[2].locate(me)
    _step(nodes, 0.0)
    _step(nodes, 0.2)
    step = air[2].landing_step(me)
    assert step is not None  # held: it does not descend
    assert np.hypot(*(step - (1.5, 0.0))) > 1.5  # it moves away from member 1
    air[1].locate((6.0, 0.0, -1.0))  # member 1 gone on
    _step(nodes, 0.4)
    assert air[2].landing_step(me) is None  # clear: it descends
    air[1].set_stage("landed")  # landed 2 m away: still within the clearance of the landing point
    air[1].locate((2.0, 0.0, -0.05))
    _step(nodes, 0.6)
    assert air[2].landing_step(me) is not None


def test_the_wire_carries_the_vehicles_altitude_and_stage_and_a_grounded_member_is_no_flyer():
    _, nodes, air = _fleet((1, 2))
    air[1].locate((0.0, 0.0, -0.05))  # on the ground, not yet taken off
    air[2].set_stage("airborne")
    air[2].locate((0.5, 0.0, -0.6))  # climbing
    _step(nodes, 0.0)
    _step(nodes, 0.2)
    p1 = nodes[2].peers[1]
    assert p1.flags & FLAG_GROUNDED and p1.position_ned[2] == np.float32(-0.05)
    assert nodes[1].peers[2].position_ned[2] == np.float32(-0.6)  # its real altitude, not its layer's
    assert nodes[2].nearest((0.5, 0.0, -0.6)) is None  # the envelope counts flyers only
    assert nodes[1].nearest((0.0, 0.0, -0.05))[2] == 2

"""The fleet's rules in the mission's own phases (issue 18, sixth pass): take-off, transit,
after the survey, landing. Declared, not looked up: ``Survey.airspace`` is an ``Airspace``
(``companion.fleet.airspace.FleetAirspace``) in a fleet, None for a vehicle alone, whose
mission is then unchanged.

* ``AirspaceFeed`` (a tick observer, registered in the connect phase): every pose to
  ``Airspace.locate`` — the others hear where this vehicle is, on the ground or climbing;
* ``wait_for_column``: before arming, until ``Airspace.takeoff`` says go;
* ``fly_legs``: the transit and the move before landing as short legs (``Airspace.leg``),
  appended as the follower flies them, each announced as the committed path;
* ``clear_landing``: after the survey, the path given out flown to its end, then steps away
  from any member within the clearance (``Airspace.landing_step``) before the descent.
"""

from __future__ import annotations

import asyncio
import collections
import math
from typing import Protocol

import numpy as np

from companion.mavlink_io.errors import LinkError
from companion.mission.tick import TickRecord

__all__ = ["Airspace", "AirspaceFeed", "wait_for_column", "fly_legs", "clear_landing",
           "TAKEOFF_WAIT_S", "LANDING_CLEAR_S", "RESERVE_M"]

TAKEOFF_WAIT_S = 300.0  # vehicle seconds a member waits for its column before it gives up (exit 1)
LANDING_CLEAR_S = 60.0  # vehicle seconds it tries to clear its landing point, then lands anyway (said)
_AHEAD = 3.0  # legs kept on the follower's path ahead of the target
QUERY_S = 0.1  # vehicle seconds between two questions to the fleet (the node's lock is the fleet thread's too)
RESERVE_M = 2.0  # the transit's committed path reaches this far beyond the legs given out


class Airspace(Protocol):
    """The fleet's side (``companion.fleet.airspace.FleetAirspace``)."""

    def locate(self, position_ned) -> None: ...

    def set_stage(self, stage: str, plan=None) -> None: ...

    def takeoff(self, position_ned) -> str | None: ...

    def leg(self, prev_xy, goal_xy, bounds=None) -> np.ndarray: ...

    def landing_step(self, position_ned, bounds=None) -> np.ndarray | None: ...


class AirspaceFeed:
    """Every tick's pose to ``airspace.locate`` (cheap: a copy under the node's lock)."""

    def __init__(self, airspace: Airspace) -> None:
        self.airspace = airspace

    def on_tick(self, r: TickRecord) -> None:
        self.airspace.locate(r.pose.position_ned)


def _timeout(m) -> float:
    return max(1.0, 5 * m.config.link.pose_timeout_s)


async def wait_for_column(m, air: Airspace) -> bool:
    """On the ground until the take-off column is this member's (``Airspace.takeoff``); False
    if a stop came first. Raises ``LinkError`` after ``TAKEOFF_WAIT_S`` vehicle seconds."""
    v = m.vehicle
    t0, said = v.pose.time_s, None
    while True:
        why = air.takeoff(v.pose.position_ned)
        if why is None:
            if said is not None:
                m.event("fleet", "take-off column clear")
            return True
        key = why.split(" (")[0]
        if key != said and not why.startswith(("claiming", "hearing")):
            m.event("fleet", f"take-off waits on the ground: {why}")
        said = key
        if m.stopping():
            return False
        if v.pose.time_s - t0 > TAKEOFF_WAIT_S:
            raise LinkError(f"take-off column not clear within {TAKEOFF_WAIT_S:g} s ({why})")
        t_next = v.pose.time_s + QUERY_S
        while v.pose.time_s < t_next and not m.stopping():
            await v.next_pose(_timeout(m))


async def fly_legs(m, air: Airspace, goal_xy, *, timeout_s: float, stage: str = "airborne") -> bool:
    """Fly to ``goal_xy`` in legs decided one at a time (``Airspace.leg``: the others'
    committed paths kept clear, or a hold); the path ends at rest on the goal. True on arrival,
    False on a stop or failsafe; ``LinkError`` after ``timeout_s`` vehicle seconds."""
    v, f, cfg = m.vehicle, m.tick.follower, m.config.mission
    goal = np.asarray(goal_xy, dtype=float).reshape(2)
    bounds = None if m.survey.umap is None else m.survey.umap.bounds
    last = np.asarray(v.pose.position_ned[:2], dtype=float) if m.last_appended is None \
        else np.asarray(m.last_appended[:2], dtype=float)
    deadline = v.pose.time_s + timeout_s
    ended = False
    given = collections.deque([last], maxlen=int(_AHEAD) + 1)  # the legs given out (the follower holds about these)
    next_ask = -math.inf
    while not m.stopping() and not m.failsafe_event.is_set():
        if not ended and f.remaining_segments < _AHEAD and v.pose.time_s >= next_ask:
            nxt = np.asarray(await asyncio.to_thread(air.leg, last, goal, bounds), dtype=float)  # off the tick's thread
            if math.hypot(*(nxt - goal)) < 1e-6:
                for _ in range(3):  # entered 3 times: the path ends on it, at rest
                    m.append((float(goal[0]), float(goal[1])), "TRANSIT")
                ended = True
            elif math.hypot(*(nxt - last)) > 1e-3:
                m.append((float(nxt[0]), float(nxt[1])), "TRANSIT")
            else:  # a hold (the others move on): ask again a little later
                next_ask = v.pose.time_s + QUERY_S
                continue
            last = nxt
            given.append(last)
            air.set_stage(stage, _committed(given, goal))
        p, vel = v.pose.position_ned, v.pose.velocity_ned
        if (ended and f.waiting_at_end and np.hypot(*(p[:2] - goal)) <= cfg.start_tolerance_m
                and float(np.linalg.norm(vel)) <= 0.1):
            return True
        if v.pose.time_s > deadline:
            raise LinkError(f"the fleet's legs to N {goal[0]:.2f} E {goal[1]:.2f} did not arrive within {timeout_s:g} s")
        await v.next_pose(_timeout(m))
    return False


def _committed(given, goal) -> list:
    """The transit's committed path on the wire: the legs given out and, beyond the last,
    ``RESERVE_M`` more toward the goal (legs are decided about ``_AHEAD`` legs before they are
    flown; measured: the legs alone let a 5-member one-home fleet pass at 1.81 m in transit,
    the whole line to the goal kept 2.5 m but blocked the members surveying near it)."""
    last = np.asarray(given[-1], dtype=float)
    d = float(np.hypot(*(goal - last)))
    ahead = [last + (goal - last) * min(1.0, RESERVE_M / d)] if d > 1e-6 else []
    return [np.asarray(p, dtype=float) for p in given] + ahead


async def clear_landing(m, air: Airspace) -> None:
    """After the survey (streaming, armed): fly out the path given out (announced to the
    others) to rest, then step away from any member within the clearance until none is
    (``Airspace.landing_step``), at most ``LANDING_CLEAR_S``; the descent may start then."""
    v, f = m.vehicle, m.tick.follower
    bounds = None if m.survey.umap is None else m.survey.umap.bounds
    end = m.last_appended
    air.set_stage("airborne", None if end is None else [end[:2]])
    t0 = next_ask = v.pose.time_s
    said = False
    while not m.failsafe_event.is_set() and v.pose.time_s - t0 <= LANDING_CLEAR_S:
        p, vel = v.pose.position_ned, v.pose.velocity_ned
        at_rest = f.waiting_at_end and float(np.linalg.norm(vel)) <= 0.15
        if at_rest and v.pose.time_s >= next_ask:
            next_ask = v.pose.time_s + QUERY_S
            step = await asyncio.to_thread(air.landing_step, p, bounds)
            if step is None:
                if said:
                    m.event("fleet", "landing point clear")
                return
            if not said:
                m.event("fleet", "landing point within the clearance of another member: moving away / holding")
                said = True
            here = np.asarray(p[:2], dtype=float)
            if math.hypot(*(step - here)) > 1e-3:
                for _ in range(3):  # the path ends on it, at rest
                    m.append((float(step[0]), float(step[1])), "TRANSIT")
                air.set_stage("airborne", [step])
        await v.next_pose(_timeout(m))
    if not m.failsafe_event.is_set():
        m.event("fleet", f"landing point not cleared within {LANDING_CLEAR_S:g} s: landing where it is")

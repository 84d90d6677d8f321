"""The control tick inside the pose's read (issue 13): pose listeners of ``PoseStreams``, the
newest pose of a read batch, and ``ControlTick.run`` on a vehicle that ticks in its read."""

from __future__ import annotations

import asyncio
import collections

import numpy as np

from companion.config import FollowerConfig
from companion.follower import Follower
from companion.mavlink_io.pose import Pose
from companion.mavlink_io.streams import PoseStreams
from companion.mission.tick import ControlTick

Q = np.array([1.0, 0.0, 0.0, 0.0])


def _pose(t: float) -> Pose:
    return Pose(t, np.array((0.0, 0.0, -1.0)), np.zeros(3), Q, t, 0.0)


class _Streams(PoseStreams):
    """The state ``PoseStreams`` expects of a backend, nothing else."""

    armed, landed_state = True, "IN_AIR"

    def __init__(self, batched: bool, ticks_in_read: bool = True) -> None:
        self._subs = []
        self._state_changed = asyncio.Event()
        self._closed = False
        self.pose = None
        self.last_heartbeat_monotonic = None
        self.dropped = collections.Counter()
        self._batched = batched
        self.ticks_in_read = ticks_in_read
        self.sent: list[tuple[float, float]] = []

    def send_attitude_target(self, q, thrust, time_s=None):
        self.sent.append((time_s, float(thrust)))
        return True

    def close(self) -> None:
        self._closed = True
        self._wake_all()


def test_a_batched_backend_gives_listeners_the_newest_pose_of_each_read():
    async def main():
        v = _Streams(batched=True)
        seen = []
        v.add_pose_listener(lambda p: seen.append(p.time_s))
        for t in (1.0, 1.02, 1.04):
            v._publish(_pose(t))
        assert seen == []                      # nothing before the read ends
        v._end_of_batch()
        v._end_of_batch()                      # an empty batch gives nothing
        v._publish(_pose(1.06))
        v._end_of_batch()
        return v, seen

    v, seen = asyncio.run(main())
    assert seen == [1.04, 1.06]
    assert v.dropped["pose_overrun"] == 2
    assert v.pose.time_s == 1.06


def test_an_unbatched_backend_calls_listeners_per_pose_and_removal_stops_them():
    async def main():
        v = _Streams(batched=False)
        seen = []

        def listener(p):
            seen.append(p.time_s)
        v.add_pose_listener(listener)
        v._publish(_pose(2.0))
        v._publish(_pose(2.02))
        v.remove_pose_listener(listener)
        v._publish(_pose(2.04))
        return seen

    assert asyncio.run(main()) == [2.0, 2.02]


def _tick(vehicle) -> ControlTick:
    tick = ControlTick(vehicle, converged_m=0.3, on_breach=lambda b: None,
                       say_event=lambda kind, msg: None)
    tick.follower = Follower(FollowerConfig(), mass_kg=1.0, hover_thrust=0.49)
    tick.follower.append_waypoint((0.0, 0.0, -1.0))
    tick.start_streaming()
    return tick


def test_the_tick_answers_each_pose_inside_the_read_and_ends_when_the_vehicle_closes():
    async def main():
        v = _Streams(batched=True)
        tick = _tick(v)
        run = asyncio.create_task(tick.run())
        await asyncio.sleep(0)                 # run() registers its listener
        for k in range(5):
            v._publish(_pose(3.0 + 0.02 * k))
            v._end_of_batch()
            assert len(v.sent) == k + 1        # answered before control returns: no task switch
            assert v.sent[-1][0] == 3.0 + 0.02 * k
        v.close()
        await asyncio.wait_for(run, 2.0)
        v._publish(_pose(4.0))
        v._end_of_batch()
        return v, tick

    v, tick = asyncio.run(main())
    assert len(v.sent) == 5 and tick.error is None  # the listener left with run()


def test_a_bug_in_the_tick_stops_streaming_and_ends_run_with_the_error():
    async def main():
        v = _Streams(batched=True)
        tick = _tick(v)

        class Broken:
            def on_tick(self, rec):
                raise RuntimeError("observer bug")
        tick.observers.append(Broken())
        run = asyncio.create_task(tick.run())
        await asyncio.sleep(0)
        v._publish(_pose(5.0))
        v._end_of_batch()
        await asyncio.wait_for(run, 2.0)
        return tick

    tick = asyncio.run(main())
    assert isinstance(tick.error, RuntimeError) and not tick.streaming


def test_a_vehicle_that_does_not_tick_in_its_read_is_read_through_poses():
    async def main():
        v = _Streams(batched=False, ticks_in_read=False)
        tick = _tick(v)
        run = asyncio.create_task(tick.run())
        await asyncio.sleep(0)
        v._publish(_pose(6.0))
        assert v.sent == []                    # not inside the read ...
        for _ in range(5):
            await asyncio.sleep(0)
        assert len(v.sent) == 1                # ... but by the control task
        v.close()
        await asyncio.wait_for(run, 2.0)

    asyncio.run(main())

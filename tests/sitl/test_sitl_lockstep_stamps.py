"""Lockstep waits for the setpoint that answers the pose just published, not a stale one."""

import asyncio

from sitl_stub.clock import Lockstep


async def _released(lockstep: Lockstep, expect_ms: int, stamps) -> bool:
    lockstep.published(expect_ms)
    task = asyncio.ensure_future(lockstep.wait(expect_ms))
    await asyncio.sleep(0)
    for s in stamps:
        lockstep.notify(s)
        await asyncio.sleep(0)
    return await task


def _stamped_client(ls: Lockstep) -> None:
    """A client that answered a few poses with their own stamps (the companion's way)."""
    for ms in range(800, 1000, 20):
        ls.published(ms)
        ls.notify(ms)


async def test_a_setpoint_for_an_older_pose_does_not_release_the_wait():
    ls = Lockstep(timeout_s=0.05)
    _stamped_client(ls)
    # answers to poses 20 and 40 ms earlier arrive late (or twice): the wait must time out
    assert await _released(ls, 1000, [980, 960, 980]) is False
    assert ls.stale == 3 and ls.timeouts == 1


async def test_the_answer_to_this_pose_releases_it():
    ls = Lockstep(timeout_s=1.0)
    _stamped_client(ls)
    assert await _released(ls, 1000, [980, 1000]) is True
    assert ls.stale == 1 and ls.timeouts == 0
    # a millisecond of rounding is still this pose
    assert await _released(ls, 1020, [1019]) is True


async def test_a_client_clock_or_no_stamp_releases_any_wait():
    ls = Lockstep(timeout_s=1.0)
    # MAVSDK stamps with its own clock, raw clients send 0: never taken for stale
    for stamp in (3, 0, None, 333, 1001):
        assert await _released(ls, 50_000, [stamp]) is True
    assert ls.stale == 0

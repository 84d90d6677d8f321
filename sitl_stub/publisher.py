"""What the server sends at one instant of simulation time: the streams due (issue 13).

``Publisher.publish_due(t)`` samples the pose estimate once, packs every stream due at ``t``
(the hot pose streams as fast frames, ``fastframes``; the others through pymavlink and the
codec, which also signs) and queues the frames on the server's outbox, where they leave as one
datagram when the server flushes at the pose.
"""

from __future__ import annotations

from sitl_stub.telemetry import NAMED_COUNTERS, POSE_STREAMS

__all__ = ["Publisher"]

_SAMPLED = frozenset(POSE_STREAMS) | {"attitude", "global_position_int"}


class Publisher:
    """Streams of one ``StubServer`` (its telemetry, schedule, codec and outbox)."""

    def __init__(self, server, fast_frames: dict):
        self.server = server
        self.fast = fast_frames            # name -> () -> frame bytes (empty with signing)

    def send_stream(self, name: str) -> None:
        """Build and send one message of stream ``name`` now."""
        srv = self.server
        tel = srv.telemetry
        if name == "counters":
            for k in NAMED_COUNTERS:
                srv.send(tel.named_value_int(NAMED_COUNTERS[k], srv.inbound.counters[k]))
            srv.send(tel.named_value_int("SETPOINTS", srv.setpoints_received))
            return
        if tel.pose is None and name in _SAMPLED:
            tel.sample_pose()
        fast = self.fast.get(name)
        if fast is not None:
            srv.outbox.queue(fast(), srv.remote)
        else:
            srv.send(getattr(tel, name)())

    def publish_due(self, t: float) -> bool:
        """Send every stream due at sim time ``t``; True if a lockstep pose went out."""
        srv = self.server
        srv.telemetry.pose = None
        names = srv.streams.due(t)
        if not names:
            return False
        pose = False
        lockstep_poses = srv.streams.lockstep
        for name in names:
            self.send_stream(name)
            if name in lockstep_poses:
                pose = True
        if pose:
            srv.pose_ticks += 1
            if srv.lockstep is not None:
                srv.lockstep.published(srv.telemetry.ms())
        return pose

"""The outer loop of the thesis (§3.3.2–3.3.4): waypoints in, attitude and thrust out.

Pure numerics (no I/O, no clock): ``StreamingBSpline`` (the path), ``VirtualTarget`` (its
progression), ``PathFollower`` (eq. 3.36), ``acceleration_to_attitude`` and
``HoverThrustEstimator`` (eq. 3.40–3.46), and ``Follower``, which ties them together for one
control tick (with ``BrakingEnvelope``, ``HandoverBlend`` and the inner-loop identification
``InnerLoopIdentifier`` / ``InnerLoopAdaptation``, our additions). See SPEC §6–8 for the
equations, errata and choices.
"""

from companion.follower.attitude import (
    AttitudeCommand,
    HoverThrustEstimator,
    acceleration_to_attitude,
    quaternion_from_euler,
)
from companion.follower.braking import BrakingEnvelope
from companion.follower.bspline import StreamingBSpline
from companion.follower.drag import DragEstimator
from companion.follower.handover import HandoverBlend
from companion.follower.identification import InnerLoopAdaptation, InnerLoopIdentifier
from companion.follower.inner_loop_model import InnerLoopModel
from companion.follower.outer_loop import Follower, FollowerCommand
from companion.follower.path_following import PathFollower
from companion.follower.virtual_target import VirtualTarget, sigma, speed_profile

__all__ = [
    "AttitudeCommand",
    "BrakingEnvelope",
    "DragEstimator",
    "Follower",
    "FollowerCommand",
    "HandoverBlend",
    "HoverThrustEstimator",
    "InnerLoopAdaptation",
    "InnerLoopIdentifier",
    "InnerLoopModel",
    "PathFollower",
    "StreamingBSpline",
    "VirtualTarget",
    "acceleration_to_attitude",
    "quaternion_from_euler",
    "sigma",
    "speed_profile",
]

"""MAVLink I/O of the companion: URLs, transport, the ``Vehicle`` (pymavlink or MAVSDK).

``open_vehicle(url, config)`` is the entry point: it returns a ``Vehicle`` (pymavlink
backend) or a ``MavsdkVehicle`` (MAVSDK v4 backend) according to ``config.backend``; both
offer the same interface (``connect``, ``poses``, ``arm``, ``set_mode``, ``takeoff``,
``land``, ``hold``, ``start_external_control``, ``disarm``, ``read_param``,
``send_attitude_target``, ``last_attitude_target``, ``mean_commanded_thrust``,
``control_role``, ``heartbeat_age``, ``pose_age``, ``drop_counts``, ``stats``,
``link_problem``, ``close``). What differs between autopilots (mode names, the hover-thrust
and take-off parameters) is an ``AutopilotFlavour`` (``autopilots/``; PX4 today), held as
``vehicle.flavour``. Only this package touches MAVLink on the companion side.

Usage (the control loop runs as its own task, so commands awaited meanwhile never stall
the setpoint stream; in lockstep the stub waits for one setpoint per pose)::

    tlog = TlogWriter(log_dir / "flight.tlog")
    vehicle = await open_vehicle("udp://:14540", config.link, frame_observer=tlog.observe)
    await vehicle.connect()                       # autopilot found, streams requested
    vehicle.set_setpoint_limits(SetpointLimits(0.05, 0.95, math.radians(35)))

    async def control():
        async for pose in vehicle.poses():        # one tick per LOCAL_POSITION_NED
            q, thrust = controller(pose.time_s, pose.position_ned, pose.velocity_ned)
            vehicle.send_attitude_target(q, thrust, time_s=pose.time_s)

    task = asyncio.create_task(control())         # pre-streams setpoints
    await vehicle.arm(); await vehicle.start_external_control()  # CommandError if refused
"""

from __future__ import annotations

from typing import Any

from companion.config import LinkConfig
from companion.mavlink_io.errors import CommandError, LinkError, SigningKeyError, UrlError
from companion.mavlink_io.pose import Pose
from companion.mavlink_io.setpoint import SetpointError, SetpointLimits
from companion.mavlink_io.signing import SigningConfig, load_key_env, load_key_file
from companion.mavlink_io.tlog import TlogWriter
from companion.mavlink_io.transport import FrameObserver, MavlinkTransport
from companion.mavlink_io.urls import MavlinkUrl, parse_url
from companion.mavlink_io.vehicle import Vehicle

__all__ = [
    "open_vehicle", "Vehicle", "MavsdkVehicle", "Pose", "CommandError", "LinkError",
    "UrlError", "SigningKeyError", "SetpointError", "SetpointLimits", "SigningConfig",
    "load_key_file", "load_key_env", "TlogWriter", "MavlinkTransport", "MavlinkUrl",
    "parse_url",
]


def __getattr__(name: str) -> Any:
    if name == "MavsdkVehicle":  # lazy: importing mavsdk loads its native core
        from companion.mavlink_io.mavsdk_backend import MavsdkVehicle
        return MavsdkVehicle
    raise AttributeError(name)


async def open_vehicle(url: str | MavlinkUrl, config: LinkConfig | None = None, *,
                       signing: SigningConfig | None = None,
                       frame_observer: FrameObserver | None = None,
                       limits: SetpointLimits | None = None) -> Any:
    """Open the link with the backend named by ``config.backend`` ("pymavlink" | "mavsdk").

    The URL is parsed first (``UrlError`` for a bad one), the signing key (from ``signing``
    or ``config.signing_key_file``/``signing_key_env``) loaded (``SigningKeyError``). The
    returned vehicle is not connected yet: ``await vehicle.connect()``.
    """
    config = config or LinkConfig()
    if isinstance(url, str):
        url = parse_url(url)
    if config.backend == "mavsdk":
        from companion.mavlink_io.mavsdk_backend import MavsdkVehicle
        return await MavsdkVehicle.open(url, config, signing=signing,
                                        frame_observer=frame_observer, limits=limits)
    return await Vehicle.open(url, config, signing=signing, frame_observer=frame_observer,
                              limits=limits)

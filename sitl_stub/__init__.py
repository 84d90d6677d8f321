"""SITL stub: a MuJoCo quadrotor with a PX4-like inner loop that speaks MAVLink like PX4.

In-process use: ``sitl_stub.server.StubServer`` (async context manager); the command line:
``sitl-stub`` (``sitl_stub.cli``).  Settings: ``sitl_stub.config.SimConfig`` /
``load_sim_config`` (``configs/vehicle.yaml``).
"""

__all__ = ["StubServer", "SimConfig", "load_sim_config"]


def __getattr__(name):  # lazy: importing the package does not load MuJoCo
    if name == "StubServer":
        from sitl_stub.server import StubServer
        return StubServer
    if name in ("SimConfig", "load_sim_config"):
        from sitl_stub import config
        return getattr(config, name)
    raise AttributeError(name)

"""The in-process Python API other tests build on: construction, ports, truth, counters."""

from __future__ import annotations

import os

import pytest

from companion.errors import InputError
from sitl_stub.server import EndpointError, StubServer
from sitl_helpers import RawClient

pytestmark = pytest.mark.timeout(30)


async def test_positional_api_paths_and_ports(tmp_path, configs_dir):
    key = tmp_path / "key.hex"
    key.write_text(os.urandom(32).hex())
    client = RawClient()
    stub = StubServer(configs_dir / "vehicle.yaml", "udp://127.0.0.1:0", 4, 20.0, True, key,
                      remote=client.addr)
    assert stub.sysid == 5 and stub.inbound.verifier is not None and stub.lockstep is not None
    async with stub:
        assert stub.port > 0 and stub.client_url == f"udpin://127.0.0.1:{client.port}"
        assert await stub.wait_until(lambda s: s.time_s > 0.5, 5)
        truth = stub.ground_truth()
        assert truth["position_ned"][2] == pytest.approx(-0.05, abs=0.01)
        assert truth["mode"] == "AUTO.LOITER" and not truth["armed"] and truth["landed"]
        assert set(stub.counters) >= {"malformed", "foreign_target", "unsigned", "bad_signature",
                                      "replayed", "stale_stream", "nan_setpoint", "nonunit_quaternion", "setpoints",
                                      "lockstep_waits"}
    client.close()


async def test_bad_arguments_and_busy_port_are_input_errors():
    with pytest.raises(InputError):
        StubServer(speed=0.0)
    with pytest.raises(InputError):
        StubServer(instance=-1)
    with pytest.raises(InputError):
        StubServer(signing_key=b"short")
    async with StubServer(bind_port=0, remote=("127.0.0.1", 9), speed=5.0) as first:
        with pytest.raises(EndpointError, match="cannot bind"):
            await StubServer(bind_port=first.port, bind_host="0.0.0.0").start()

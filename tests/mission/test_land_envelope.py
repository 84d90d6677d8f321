"""Landing: the path envelope is off once the land command is on its way (bench world: a
COMMAND_ACK 1.3 s of vehicle time late under load, the vehicle already descending, gave a
"1.27 m off the path vertically" failsafe: hold, in the middle of the landing)."""

import asyncio
from types import SimpleNamespace

from companion.config import CompanionConfig
from companion.mission.phases import Land, MissionState


class _Vehicle:
    autopilot = object()
    armed = True
    landed_state = "IN_AIR"

    def __init__(self, tick):
        self.tick = tick
        self.envelope_during_land = "unset"

    def heartbeat_age(self):
        return 0.0

    async def land(self):
        self.envelope_during_land = self.tick.envelope  # what the ticks check while it descends
        await asyncio.sleep(0)
        self.landed_state, self.armed = "ON_GROUND", False

    async def wait_for(self, pred, timeout_s, what):
        assert pred(self), what

    async def disarm(self):
        self.armed = False


def test_the_envelope_is_off_while_the_land_command_waits_for_its_ack():
    tick = SimpleNamespace(envelope=object(), stop_streaming=lambda: None)
    vehicle = _Vehicle(tick)
    events = []
    m = SimpleNamespace(vehicle=vehicle, config=CompanionConfig(), tick=tick,
                        watchdog=SimpleNamespace(expect_external=True), survey=SimpleNamespace(airspace=None),
                        failsafe_event=asyncio.Event(), outcome=SimpleNamespace(landed=False, disarmed=False, error=None),
                        event=lambda kind, msg: events.append((kind, msg)))
    state = asyncio.run(Land().run(m))
    assert state is MissionState.DONE and m.outcome.landed and m.outcome.disarmed
    assert vehicle.envelope_during_land is None

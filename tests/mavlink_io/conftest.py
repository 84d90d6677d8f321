import pathlib

import pytest

from companion.config import LinkConfig

_HERE = pathlib.Path(__file__).parent


def pytest_collection_modifyitems(items):
    """Every test here gets a 30 s timeout unless it sets its own."""
    for item in items:
        if _HERE in pathlib.Path(str(item.fspath)).parents and \
                item.get_closest_marker("timeout") is None:
            item.add_marker(pytest.mark.timeout(30))


@pytest.fixture
def fast_link() -> LinkConfig:
    """Short timeouts so retry/timeout tests stay fast."""
    return LinkConfig(command_timeout_s=0.2, command_retries=2, connect_timeout_s=3.0,
                      heartbeat_rate_hz=5.0, pose_rate_hz=50.0,
                      command_in_progress_timeout_s=2.0)

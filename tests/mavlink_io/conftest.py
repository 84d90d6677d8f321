import pytest

from companion.config import LinkConfig

pytestmark = pytest.mark.timeout(30)


@pytest.fixture
def fast_link() -> LinkConfig:
    """Short timeouts so retry/timeout tests stay fast."""
    return LinkConfig(command_timeout_s=0.2, command_retries=2, connect_timeout_s=3.0,
                      heartbeat_rate_hz=5.0, pose_rate_hz=50.0,
                      command_in_progress_timeout_s=2.0)

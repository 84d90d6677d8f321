"""MAVLink 2 signing for the companion: the shared implementation (``mavwire``), re-exported.

Keys: ``mavwire.keys`` (one loader). Verification, refusals and outgoing stamps:
``mavwire.signing``. State kept across restarts (``<key file>.state``): ``mavwire.signing_state``.
"""

from __future__ import annotations

from mavwire.keys import SigningKey, load_key_env, load_key_file
from mavwire.signing import (MAVLINK_IFLAG_SIGNED, SIGNATURE_BLOCK_LEN, Refusal,
                             SignatureVerifier, SigningConfig, signing_timestamp_now)

__all__ = [
    "SigningConfig",
    "SignatureVerifier",
    "Refusal",
    "SigningKey",
    "load_key_file",
    "load_key_env",
    "signing_timestamp_now",
    "MAVLINK_IFLAG_SIGNED",
    "SIGNATURE_BLOCK_LEN",
]

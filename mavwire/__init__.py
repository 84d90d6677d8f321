"""The MAVLink wire layer shared by the companion and the SITL stub (imports neither).

Modules, one concern each:

- ``errors``: ``InputError`` (refused outside input, exit status 2) and its wire kinds.
- ``typed_config``: ``from_dict`` / ``ConfigError`` / ``load_config_file``: frozen dataclasses
  built from YAML mappings.
- ``keys``: the one signing-key loader (file or environment variable).
- ``signing``: MAVLink 2 signing: ``Refusal``, ``SigningConfig``, ``SignatureVerifier``,
  outgoing stamps that follow the clock.
- ``signing_state``: the newest timestamps kept across restarts in ``<key>.state``.
- ``signing_session``: one link end's verifier, outgoing stamps and state file together.
- ``codec``: ``MavlinkCodec``, the one framer/parser/packer over pymavlink (MAVLink 2), with a
  fast path that checks but does not decode the ids nobody reads.
- ``rxtime``: datagrams with the kernel's receive time (``SO_TIMESTAMPNS``).
- ``packing``: ``FrameWriter``, fast unsigned packing of hot telemetry.
- ``urls``: the one URL parser (udp://, udpin://, udpout://, tcp://, serial://, pymavlink forms).
- ``px4_modes``: PX4 custom-mode tables (SPEC §9).
- ``messages``: the message ids that must be signed (setpoints, commands).
- ``frames``: quaternion / Euler helpers (Hamilton [w, x, y, z], body FRD -> NED).
"""

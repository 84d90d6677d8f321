"""Errors of the MAVLink I/O package.

``UrlError`` and ``SigningKeyError`` (from ``mavwire.errors``) are bad outside input and so
``InputError``s: the command line turns them into exit status 2 with one line. ``LinkError``
is a link that cannot be opened or was lost. ``CommandError`` is a command the autopilot refused or never acknowledged;
it carries the MAVLink command id, the autopilot's ``MAV_RESULT`` (``None`` when no ack came)
and the last STATUSTEXT the autopilot sent, if any.
"""

from __future__ import annotations

from mavwire.errors import SigningKeyError, UrlError

__all__ = ["UrlError", "SigningKeyError", "LinkError", "CommandError", "MAV_RESULT_NAMES"]

#: MAV_RESULT values by number (MAVLink common.xml).
MAV_RESULT_NAMES = {
    0: "ACCEPTED",
    1: "TEMPORARILY_REJECTED",
    2: "DENIED",
    3: "UNSUPPORTED",
    4: "FAILED",
    5: "IN_PROGRESS",
    6: "CANCELLED",
    7: "COMMAND_LONG_ONLY",
    8: "COMMAND_INT_ONLY",
    9: "COMMAND_UNSUPPORTED_MAV_FRAME",
}


class LinkError(RuntimeError):
    """The link cannot be opened, or is closed while something waits on it."""


class CommandError(RuntimeError):
    """A command the autopilot refused, or never acknowledged.

    Attributes
    ----------
    command : int
        MAV_CMD id (e.g. 400 for MAV_CMD_COMPONENT_ARM_DISARM).
    name : str
        Human name of the command ("arm", "set_mode OFFBOARD", ...).
    result : int | None
        The autopilot's MAV_RESULT, or ``None`` when no final ack arrived (timeout).
    statustext : str | None
        The last STATUSTEXT received from the autopilot before the failure, if any.
    backend_result : str | None
        The backend's own result name (MAVSDK ``ActionResult`` name) when there is one.
    """

    def __init__(
        self,
        command: int,
        name: str,
        result: int | None,
        statustext: str | None = None,
        backend_result: str | None = None,
        detail: str = "",
    ) -> None:
        self.command = int(command)
        self.name = name
        self.result = result
        self.statustext = statustext
        self.backend_result = backend_result
        if result is None and backend_result not in (None, "TIMEOUT"):
            what = "refused before any COMMAND_ACK"
        elif result is None:
            what = "no final COMMAND_ACK (timeout)"
        else:
            what = f"MAV_RESULT_{MAV_RESULT_NAMES.get(result, str(result))} ({result})"
        msg = f"{name} (MAV_CMD {self.command}) failed: {what}"
        if backend_result:
            msg += f" [{backend_result}]"
        if detail:
            msg += f"; {detail}"
        if statustext:
            msg += f'; autopilot says: "{statustext}"'
        super().__init__(msg)

    @property
    def timed_out(self) -> bool:
        """True when the command was sent but never acknowledged."""
        return self.result is None and self.backend_result in (None, "TIMEOUT")

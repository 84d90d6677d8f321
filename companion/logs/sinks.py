"""Several flight logs fed as one: ``ticks.npz`` (``FlightLog``) and ``flight.mcap`` (``McapLog``).

The mission writes to one object with FlightLog's methods; this fans each call out to every
sink. The first sink is the record of the flight (its ``event`` record is returned); a sink that
fails never stops the others nor the flight (each sink reports its own write errors from
``save``).
"""

from __future__ import annotations

from typing import Protocol

from companion.logs.flightlog import FlightLog

__all__ = ["LogSink", "LogSinks"]


class LogSink(Protocol):
    def tick(self, **values) -> None: ...
    def tick_row(self, row) -> None: ...
    def event(self, kind: str, message: str, vehicle_time_s: float | None = None, **extra) -> dict: ...
    def waypoint(self, ned, state: str, vehicle_time_s: float) -> None: ...
    def map_used(self, vehicle_time_s: float, umap) -> None: ...
    def save(self, meta: dict | None = None) -> list[str]: ...


class LogSinks:
    """``FlightLog``'s interface over ``primary`` (the flight's record) and ``others``."""

    def __init__(self, primary: FlightLog, *others: LogSink) -> None:
        self.primary = primary
        self.sinks = (primary, *others)

    def tick(self, **values) -> None:
        for s in self.sinks:
            s.tick(**values)

    def tick_row(self, row) -> None:
        for s in self.sinks:
            s.tick_row(row)

    def event(self, kind: str, message: str, vehicle_time_s: float | None = None, **extra) -> dict:
        rec = self.primary.event(kind, message, vehicle_time_s, **extra)
        for s in self.sinks[1:]:
            s.event(kind, message, vehicle_time_s, **extra)
        return rec

    def waypoint(self, ned, state: str, vehicle_time_s: float) -> None:
        for s in self.sinks:
            s.waypoint(ned, state, vehicle_time_s)

    def map_used(self, vehicle_time_s: float, umap) -> None:
        for s in self.sinks:
            s.map_used(vehicle_time_s, umap)

    def save(self, meta: dict | None = None) -> list[str]:
        """Every sink saved (the secondary ones first, so the primary's ``meta.json`` lists
        their errors too); returns the write errors of all of them."""
        for s in self.sinks[1:]:
            self.primary.log_errors.extend(e for e in s.save(meta) if e not in self.primary.log_errors)
        return self.primary.save(meta)

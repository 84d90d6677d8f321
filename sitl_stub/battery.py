"""Battery state of charge from the motor commands (pure, simulation time; SPEC §9 stub).

Current ``I = idle + full * mean(u_i)^1.5`` (motor power grows about as thrust^1.5), charge
integrated in simulated time; cell voltage linear between BAT1_V_EMPTY and BAT1_V_CHARGED in the
remaining charge, minus the ``I R`` sag of the pack.
"""

from __future__ import annotations

__all__ = ["Battery"]


class Battery:
    """One pack: capacity (mAh), cells, and the draw model."""

    def __init__(self, capacity_mah: float, cells: int, full_current_a: float = 40.0,
                 idle_current_a: float = 0.5, v_charged: float = 4.05, v_empty: float = 3.6,
                 resistance_ohm: float = 0.02):
        self.capacity_mah = capacity_mah
        self.cells = cells
        self.full_a, self.idle_a = full_current_a, idle_current_a
        self.v_charged, self.v_empty, self.r = v_charged, v_empty, resistance_ohm
        self.consumed_mah = 0.0
        self.current_a = 0.0

    def update(self, dt: float, motor_cmd, armed: bool) -> None:
        """Draw for ``dt`` s at the current motor commands (0..1)."""
        u = sum(max(0.0, min(1.0, m)) for m in motor_cmd) / max(len(motor_cmd), 1)
        self.current_a = (self.idle_a + self.full_a * u ** 1.5) if armed else self.idle_a * 0.2
        self.consumed_mah += self.current_a * dt / 3.6

    @property
    def remaining(self) -> float:
        """State of charge 0..1."""
        return max(0.0, 1.0 - self.consumed_mah / self.capacity_mah)

    def cell_voltage(self) -> float:
        ocv = self.v_empty + (self.v_charged - self.v_empty) * self.remaining
        return max(0.0, ocv - self.current_a * self.r / self.cells)

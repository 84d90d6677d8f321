"""PX4 commander/navigator semantics: arming, custom modes, offboard entry and loss, landing.

Pure logic on simulation time (s), no I/O: the server hands it commands and validated offboard
setpoints, ``Simulation`` calls ``tick`` at the position-loop rate with the true state; what PX4
would say on its console is queued in ``statustext`` as ``(severity, text)``.

Matched PX4 behaviour (commander.cpp / navigator):
- arming refused in the air, in OFFBOARD without a setpoint stream, in Land; disarming refused
  in the air unless forced (param2 = 21196); denials acked TEMPORARILY_REJECTED + STATUSTEXT;
- auto-disarm COM_DISARM_LAND s after landing, COM_DISARM_PRFLT s after arming without takeoff;
  on disarm the mode returns to the last user mode that allows arming (not Land/Takeoff);
- OFFBOARD (and arming in it) only with an offboard signal: like PX4's ``offboardCheck``, one
  setpoint received within the last COM_OF_LOSS_T suffices; offboard loss after COM_OF_LOSS_T
  without one: failsafe Hold, then after COM_FAIL_ACT_T the COM_OBL_RC_ACT action (Return,
  Land, or disarm; the stick modes fall back to Land);
- AUTO.MISSION and AUTO.RTL fly the navigator's targets (see ``navigator.py``);
- NAV_TAKEOFF -> AUTO.TAKEOFF, then AUTO.LOITER, as v1.15's takeoff.cpp (``takeoff``); NAV_LAND
  -> AUTO.LAND at MPC_LAND_SPEED; POSCTL/ALTCTL hold position (no sticks).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from mavwire.frames import yaw_from_quat
from mavwire.px4_modes import encode_px4_mode, px4_custom_mode
from sitl_stub.config import AutopilotParams
from sitl_stub.manual import stick_velocity
from sitl_stub.navigator import Navigator
from sitl_stub.params import PX4_PARAMS

__all__ = ["Mode", "MODES_BY_CUSTOM", "Autopilot", "AttitudeSetpoint", "PositionSetpoint",
           "MAV_RESULT", "LANDED_STATE"]

FORCE_MAGIC = 21196.0
_TICK_S = 0.02            # ``tick`` runs at the position-loop rate (50 Hz)


class Mode:
    """PX4 custom modes: name -> (main, sub) as in HEARTBEAT custom_mode (SPEC §9)."""

    ALTCTL = "ALTCTL"
    POSCTL = "POSCTL"
    OFFBOARD = "OFFBOARD"
    TAKEOFF = "AUTO.TAKEOFF"
    LOITER = "AUTO.LOITER"
    LAND = "AUTO.LAND"
    MISSION = "AUTO.MISSION"
    RTL = "AUTO.RTL"
    #: the modes the stub flies, (main, sub) from the shared PX4 tables
    CUSTOM = {name: encode_px4_mode(name) for name in (ALTCTL, POSCTL, OFFBOARD, TAKEOFF, LOITER,
                                                       LAND, MISSION, RTL)}
    custom_mode = staticmethod(px4_custom_mode)    # HEARTBEAT word: (main << 16) | (sub << 24)


MODES_BY_CUSTOM = {v: k for k, v in Mode.CUSTOM.items()}
MAV_RESULT = {"ACCEPTED": 0, "TEMPORARILY_REJECTED": 1, "DENIED": 2, "UNSUPPORTED": 3, "FAILED": 4}
LANDED_STATE = {"UNDEFINED": 0, "ON_GROUND": 1, "IN_AIR": 2, "TAKEOFF": 3, "LANDING": 4}


@dataclass(frozen=True)
class AttitudeSetpoint:
    """Offboard attitude/rate setpoint: q (FRD->NED) or None, body rates (rad/s) or None, thrust 0..1."""

    q: tuple | None
    rates: tuple | None
    thrust: float


@dataclass(frozen=True)
class PositionSetpoint:
    """Offboard NED setpoint; None entries are ignored (type_mask)."""

    position: tuple
    velocity: tuple
    acceleration: tuple
    yaw: float | None
    yaw_rate: float | None


class Autopilot:
    """Arming state, flight mode, landed state and offboard bookkeeping."""

    def __init__(self, params: AutopilotParams, hover_thrust: float):
        self.p = params
        self.hover = hover_thrust
        self.armed = False
        self.mode = Mode.LOITER
        self.mode_after_disarm = Mode.LOITER   # last user mode that allows arming (PX4 intention)
        self.landed = True
        self.ever_in_air = False
        self.failsafe = False
        self.statustext: list = []
        self.setpoint: AttitudeSetpoint | PositionSetpoint | None = None
        self.setpoint_count = 0
        self.setpoint_times = [-1e9, -1e9]     # last two arrival times (s)
        self.hold_position = None              # NED target of hold-like modes
        self.hold_yaw = 0.0
        self.takeoff_alt_ned = -params.takeoff_alt_m
        self.takeoff_from_ground = False
        self._armed_at = 0.0
        self._landed_since = 0.0
        self._ground_since = None
        self._failsafe_at = 0.0
        self.takeoff_alt_param = params.takeoff_alt_m
        self.land_speed = params.land_speed
        self.loss_s = params.offboard_loss_s          # COM_OF_LOSS_T (PARAM_SET-able)
        self.disarm_land_s = params.disarm_land_s     # COM_DISARM_LAND (PARAM_SET-able)
        defaults = {n: d for n, (_, d) in PX4_PARAMS.items()}
        defaults["COM_FAIL_ACT_T"] = params.failsafe_hold_s
        self.nav = Navigator(defaults)
        self.nav_landing = False                      # AUTO.MISSION / AUTO.RTL descending
        self.sticks = None                            # MANUAL_CONTROL, normalized (x, y, z, r)
        self._sticks_at = -1e9
        self.manual = None                            # (pos_sp, vel_sp) of POSCTL/ALTCTL sticks
        self.speed_override = None                    # DO_CHANGE_SPEED ground speed (m/s)

    def cruise_speed(self) -> float | None:
        """Horizontal speed limit of AUTO.MISSION / AUTO.RTL (PX4: MPC_XY_CRUISE unless
        DO_CHANGE_SPEED set one); None in the other modes (MPC_XY_VEL_MAX)."""
        if self.mode not in (Mode.MISSION, Mode.RTL):
            return None
        if self.speed_override is not None:
            return self.speed_override
        return self.nav.params["MPC_XY_CRUISE"]

    def change_speed(self, speed: float) -> int:
        """MAV_CMD_DO_CHANGE_SPEED ground speed (param2; -1 = back to the default)."""
        if speed == -1.0:
            self.speed_override = None
        elif math.isfinite(speed) and 0.1 <= speed <= 100.0:
            self.speed_override = speed
        else:
            return MAV_RESULT["DENIED"]
        return MAV_RESULT["ACCEPTED"]

    def use_params(self, values: dict) -> None:
        """Read navigator and failsafe parameters from the live table ``values``."""
        self.nav.params = values

    # -- offboard stream ----------------------------------------------------------------------
    def offboard_signal(self, now: float) -> bool:
        """Setpoints arriving recently enough that the offboard link counts as alive."""
        return now - self.setpoint_times[1] <= self.loss_s

    def offer_setpoint(self, sp, now: float) -> None:
        """A validated offboard setpoint (attitude or position) arrived at sim time ``now``."""
        self.setpoint = sp
        self.setpoint_count += 1
        self.setpoint_times = [self.setpoint_times[1], now]

    def offer_sticks(self, sticks: tuple, now: float) -> None:
        """MANUAL_CONTROL arrived: normalized (x, y, z, r), see ``manual.py``."""
        if self.sticks is None and self._sticks_at > -1e9:
            self._say(6, "Manual control regained")
        self.sticks = sticks
        self._sticks_at = now

    # -- commands -----------------------------------------------------------------------------
    def _say(self, severity: int, text: str) -> None:
        self.statustext.append((severity, text[:50]))

    def _deny(self, text: str) -> int:
        self._say(4, text)
        return MAV_RESULT["TEMPORARILY_REJECTED"]

    def arm(self, arm: bool, force: bool, now: float, state) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM; returns a MAV_RESULT."""
        if arm:
            if self.armed:
                return MAV_RESULT["ACCEPTED"]
            # PX4 runs the arming checks for every external arm request (force only matters
            # for disarming), so ``force`` is ignored here.
            if not self.landed:
                return self._deny("Arming denied: vehicle is in the air")
            if self.mode == Mode.OFFBOARD and not self.offboard_signal(now):
                return self._deny("Arming denied: no offboard signal")
            if self.mode == Mode.LAND:
                return self._deny("Arming denied: not allowed in Land mode")
            self.armed = True
            self._armed_at = now
            self.ever_in_air = False
            self.failsafe = False
            self._say(6, "Armed by external command")
            if self.mode == Mode.TAKEOFF:
                self._begin_takeoff(state)
            return MAV_RESULT["ACCEPTED"]
        if not self.armed:
            return MAV_RESULT["ACCEPTED"]
        if not self.landed and not force:
            return self._deny("Disarming denied: not landed")
        self._disarm("Disarmed by external command")
        return MAV_RESULT["ACCEPTED"]

    def _disarm(self, text: str) -> None:
        """PX4 ``UserModeIntention::onDisarm``: back to the last user mode that allows arming
        (Land and Takeoff do not; failsafe modes were never the user's)."""
        self.armed = False
        self.failsafe = False
        self._say(6, text)
        self.mode = self.mode_after_disarm

    def set_mode(self, name: str, now: float, state) -> int:
        """Switch to a PX4 mode by name; OFFBOARD needs a live setpoint stream."""
        if name == Mode.OFFBOARD and not self.offboard_signal(now):
            return self._deny("Switching to Offboard denied: no setpoint stream")
        if name == Mode.MISSION and not self.nav.items:
            return self._deny("Mission rejected: no valid mission available")
        if name == Mode.RTL and self.landed:
            return self._deny("Return denied: vehicle landed")
        self._enter(name, state)
        self.failsafe = False
        if name not in (Mode.LAND, Mode.TAKEOFF):
            self.mode_after_disarm = name
        return MAV_RESULT["ACCEPTED"]

    def takeoff(self, alt_amsl: float, now: float, state) -> int:
        """NAV_TAKEOFF as PX4 >= 1.15 (takeoff.cpp; PR 20908 removed the raise to MIS_TAKEOFF_ALT):
        param7 AMSL target, NaN = MIS_TAKEOFF_ALT above the current (landed: home) altitude, one
        below it replaced by it ("Already higher"); landed and already there: Hold."""
        z = 0.0 if self.landed else state[0][2]
        target = self.p.home_alt_m - alt_amsl
        if not math.isfinite(alt_amsl):
            target = z - self.takeoff_alt_param
            self._say(6, f"Using default takeoff altitude: {self.takeoff_alt_param:.1f} m")
        if target > z:
            target = z
            self._say(2, "Already higher than takeoff altitude")
        self.takeoff_alt_ned = target
        self._enter(Mode.LOITER if self.landed and target > -0.15 else Mode.TAKEOFF, state)
        self.failsafe = False
        return MAV_RESULT["ACCEPTED"]

    def reposition(self, target_ned, yaw: float, now: float, state) -> int:
        """MAV_CMD_DO_REPOSITION: Hold at a new position (None entries: keep the current)."""
        if not self.armed or self.landed:
            return self._deny("Reposition denied: vehicle not flying")
        pos = state[0]
        self._enter(Mode.LOITER, state)
        self.failsafe = False
        self.mode_after_disarm = Mode.LOITER
        self.hold_position = tuple(t if t is not None else c for t, c in zip(target_ned, pos))
        if math.isfinite(yaw):
            self.hold_yaw = math.radians(yaw)
        return MAV_RESULT["ACCEPTED"]

    def _enter(self, name: str, state) -> None:
        pos = state[0]
        yaw = yaw_from_quat(state[2])
        if name != self.mode:
            self._say(6, f"Mode: {name}")
        self.mode = name
        if name in (Mode.LOITER, Mode.POSCTL, Mode.ALTCTL, Mode.LAND, Mode.MISSION):
            self.hold_position = (pos[0], pos[1], pos[2])
            self.hold_yaw = yaw
        if name == Mode.TAKEOFF:
            self._begin_takeoff(state)
        self.nav_landing = False
        if name != Mode.MISSION:
            self.speed_override = None
        if name == Mode.RTL:
            self.nav.rtl_start(pos, 0.0)
            self.hold_yaw = yaw

    def _begin_takeoff(self, state) -> None:
        pos = state[0]
        self.hold_position = (pos[0], pos[1], self.takeoff_alt_ned)
        self.hold_yaw = yaw_from_quat(state[2])

    # -- periodic -----------------------------------------------------------------------------
    def tick(self, now: float, state, on_ground: bool, thrust_sp: float) -> None:
        """Land detector, takeoff completion, offboard loss failsafe, auto-disarm."""
        pos, vel = state[0], state[1]
        # Land detector: ground contact, slow, little thrust, for 0.5 s (LNDMC-like).
        slow = abs(vel[2]) < 0.5 and math.hypot(vel[0], vel[1]) < 1.5
        low_thrust = (not self.armed) or thrust_sp < 0.8 * self.hover
        if on_ground and slow and low_thrust:
            if self._ground_since is None:
                self._ground_since = now
            if not self.landed and now - self._ground_since >= 0.5:
                self.landed = True
                self._landed_since = now
                if self.armed:
                    self._say(6, "Landing detected")
        else:
            self._ground_since = None
            if self.landed and not on_ground:
                self.landed = False
                self.ever_in_air = True
                if self.armed:
                    self._say(6, "Takeoff detected")
        if not self.armed:
            return
        if self.mode == Mode.TAKEOFF and not self.landed and pos[2] <= self.takeoff_alt_ned + 0.15:
            target = self.hold_position
            self._enter(Mode.LOITER, state)
            self.hold_position = target   # navigator loiters at the takeoff setpoint
        if self.mode in (Mode.MISSION, Mode.RTL):
            self._navigate(now, state)
        self._manual(now, state)
        if self.mode in (Mode.MISSION, Mode.RTL):
            self._navigate(now, state)
        self._manual(now, state)
        if self.mode == Mode.OFFBOARD and not self.offboard_signal(now):
            self._enter(Mode.LOITER, state)
            self.failsafe = True
            self._failsafe_at = now
            self._say(3, "Failsafe activated: no offboard signal, Hold")
        hold_s = self.nav.params["COM_FAIL_ACT_T"]
        if self.failsafe and self.mode == Mode.LOITER and now - self._failsafe_at >= hold_s:
            self._failsafe_action(state)
        if self.landed:
            if self.ever_in_air and now - self._landed_since >= self.disarm_land_s:
                self._disarm("Disarmed by landing")
            elif not self.ever_in_air and now - self._armed_at >= self.p.disarm_preflight_s:
                self._disarm("Disarmed by auto preflight disarming")

    def _manual(self, now: float, state) -> None:
        """POSCTL / ALTCTL sticks, and manual control loss (COM_RC_LOSS_T -> NAV_RCL_ACT)."""
        self.manual = None
        if self.sticks is None:
            return
        params = self.nav.params
        if now - self._sticks_at > params["COM_RC_LOSS_T"]:
            self.sticks = None
            if self.mode in (Mode.POSCTL, Mode.ALTCTL) and not self.landed:
                action = int(params["NAV_RCL_ACT"])
                self._say(3, "Failsafe activated: manual control lost")
                if action in (1, 2, 3):
                    self._enter({1: Mode.LOITER, 2: Mode.RTL, 3: Mode.LAND}[action], state)
                    self.failsafe = True
                elif action in (5, 6):
                    self._disarm("Failsafe: Disarm")
            return
        if self.mode not in (Mode.POSCTL, Mode.ALTCTL):
            return
        pos = state[0]
        horizontal, vertical, yaw_rate = stick_velocity(self.sticks, self.hold_yaw, params)
        self.hold_yaw += yaw_rate * _TICK_S
        hp = self.hold_position or tuple(pos)
        if self.landed and (vertical is None or vertical > 0):
            return
        if horizontal is not None or self.mode == Mode.ALTCTL:
            hp = (pos[0], pos[1], hp[2])
        if vertical is not None:
            hp = (hp[0], hp[1], pos[2])
        self.hold_position = hp
        vel = (None, None, vertical) if horizontal is None else (*horizontal, vertical)
        if self.mode == Mode.ALTCTL and horizontal is None:
            vel = (0.0, 0.0, vertical)
        p_sp = tuple(None if v is not None else h for v, h in zip(vel, hp))
        self.manual = (p_sp, vel)

    def _failsafe_action(self, state) -> None:
        """After COM_FAIL_ACT_T of Hold: COM_OBL_RC_ACT 3 Return, 6/7 terminate/disarm, else
        Land (0-2 need sticks the stub has not got, 4 Land, 5 Hold falls back to Land)."""
        action = int(self.nav.params["COM_OBL_RC_ACT"])
        self._failsafe_at = float("inf")
        if action == 3 and not self.landed:
            self._enter(Mode.RTL, state)
            self._say(3, "Failsafe: Return")
        elif action in (6, 7):
            self._disarm("Failsafe: Disarm")
            return
        else:
            self._enter(Mode.LAND, state)
            self._say(3, "Failsafe: Land")
        self.failsafe = True

    def _navigate(self, now: float, state) -> None:
        """AUTO.MISSION / AUTO.RTL: the navigator's target becomes the hold position."""
        pos = state[0]
        if self.mode == Mode.RTL:
            self.hold_position, self.nav_landing = self.nav.rtl_step(pos)
            return
        if self.nav_landing and self.landed:
            self.nav.landed_on_item()
        target, action = self.nav.mission_step(now, pos)
        if self.nav.speed_change is not None:
            self.change_speed(self.nav.speed_change)
            self.nav.speed_change = None
        if action == "rtl":
            self._enter(Mode.RTL, state)
        elif action == "done" and not self.landed:
            self._say(6, "Mission finished, loitering")
            self._enter(Mode.LOITER, state)
        else:
            self.hold_position = target
            self.nav_landing = action in ("land", "done")

    def landed_state(self) -> int:
        """MAV_LANDED_STATE for EXTENDED_SYS_STATE."""
        if self.landed:
            return LANDED_STATE["ON_GROUND"]
        if self.mode == Mode.TAKEOFF:
            return LANDED_STATE["TAKEOFF"]
        if self.mode == Mode.LAND or self.nav_landing:
            return LANDED_STATE["LANDING"]
        return LANDED_STATE["IN_AIR"]

"""The mission: phases (connect, take off, hand over, survey, land) over a ``MissionState``.

* ``mission.py``   ``Mission``: the shared context and the phase sequence;
* ``phases.py``    one small class per phase (``async run(mission) -> next state``);
* ``tick.py``      ``ControlTick``: one setpoint per pose, then the declared observers; holds
                   the autopilot's own command until external control is accepted;
* ``observers.py`` tick observers: flight log, waypoint feed, planner/estimator/score feed;
* ``envelope.py``  ``Envelope``: path, geofence and ceiling limits (failsafe kinds);
* ``watchdog.py``  ``LinkWatchdog``: stale pose, lost heartbeat, the autopilot taking over;
* ``survey.py``    ``Survey``: the map, the planner and the coverage (the map's one route in);
* ``worker.py``    ``SurveyWorker``: planner and map source in a thread, off the tick;
* ``waypoints.py`` ``WaypointSource``, ``FixedWaypoints``; ``state.py`` the enum, the outcome.
"""

from companion.mission.mission import Mission
from companion.mission.phases import VehicleNotOurs
from companion.mission.state import FAILSAFE_KINDS, MissionOutcome, MissionState
from companion.mission.survey import Survey
from companion.mission.tick import ControlTick, TickObserver, TickRecord
from companion.mission.waypoints import FixedWaypoints, WaypointSource

__all__ = ["Mission", "MissionOutcome", "MissionState", "FixedWaypoints", "WaypointSource",
           "Survey", "ControlTick", "TickObserver", "TickRecord", "VehicleNotOurs",
           "FAILSAFE_KINDS"]

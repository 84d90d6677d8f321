"""A fleet (issue 18): several companions survey one map together over Zenoh.

``messages`` (the versioned wire format, validated at the edge), ``ledger`` (``FleetCoverage``:
the others' footprint segments merged exactly once), ``bus`` / ``zenoh_bus`` (the transport
protocol, an in-memory bus with loss, duplicates and reordering, and Zenoh), ``allocation``
(a consensus-based bundle auction over the map's peaks), ``separation`` (altitude layers,
planned-path deconfliction, the measured-separation monitor), ``policy`` (the planner's stop
policy that respects the others' claims), ``node`` (``FleetNode``: one vehicle's member of the
fleet) and ``source`` (``FleetWaypoints``: the survey's waypoint source in a fleet).

Kept import-free: ``companion.config`` imports ``companion.fleet.settings``.
"""

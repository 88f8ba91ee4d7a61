"""Planning on a map: the path planner and its waypoints, the protocol's start/goal pairs,
and the recoveries (backing up, planned manoeuvres) of a car that makes no progress."""

"""Maps: occupancy grids and the buildings they come from — the procedural generator (rooms,
layout), ROS map_server files, hand-drawn buildings and the atlas picture. No pybullet, no
planner."""

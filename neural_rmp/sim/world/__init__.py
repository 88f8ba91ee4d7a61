"""The pybullet world of a map: its bodies, the car's laser and camera, the 2-D ray caster and
the footprint collision test."""

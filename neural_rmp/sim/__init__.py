"""The simulator's spaces in three rooms and the registry over them: ``maps`` (grids and the
buildings they come from), ``world`` (the pybullet world and the car's sensors) and
``planning`` (paths, episodes, recoveries); ``spaces`` names every space, ``slam`` maps one
as a SLAM system would and ``conditioning`` cleans a map on load."""

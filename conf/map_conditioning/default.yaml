# ROS and SLAM maps on load (neural_rmp/sim/conditioning.py); the procedural spaces are never
# conditioned. Values chosen on the SLAM maps of train spaces (spaces=slam_train, seed 300,
# docs/results.md, "The expert in real buildings"); the dataclass defaults are the same.
enabled: true       # false: maps are read and planned on as written
speck_area: 0.08    # m²: grey (unknown) blobs up to this size inside free space become free
occupied_speck_area: 0.04  # m²: occupied blobs up to this size with nothing else blocked within
                           # occupied_speck_isolation become free too (0: off, they stay)
occupied_speck_isolation: 0.15  # m (more than close_gaps: a wall piece that close_gaps rejoins stays)
speck_clusters: true   # specks (grey or occupied) within occupied_speck_isolation of one another
                       # are one cluster, cleared when it is isolated and small (speck_area in
                       # all, occupied_speck_area of it occupied); false: each speck alone
min_obstacle: 0.0   # m: occupied blobs smaller than this across are grown to it (0: off)
close_gaps: 0.12    # m: free gaps up to this wide between blocked cells are closed
min_passage: null   # m: the planner plans through no gap narrower than this on maps (its
                    # inflation radius at least half of it); null: the planner as configured
path_visibility: true   # the planner's visibility_along_path on maps (false: as configured)

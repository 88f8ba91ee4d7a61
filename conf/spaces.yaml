# The named indoor spaces, NAME: style (home | office | hall | corridor | openplan | lab). Each is generated procedurally
# and deterministically from its name (neural_rmp/sim/maps/generator.py): the same name always gives
# the same space. Train and holdout spaces never share a name, hence never a layout.
resolution: 0.05    # occupancy grid cell size, m
min_passage: 0.55   # narrowest passage furniture may leave between rooms, m
train:
  home_01: home
  home_02: home
  home_03: home
  home_04: home
  home_05: home
  home_06: home
  home_07: home
  home_08: home
  office_01: office
  office_02: office
  office_03: office
  office_04: office
  office_05: office
  hall_01: hall
  hall_02: hall
holdout:
  home_h1: home
  home_h2: home
  office_h1: office
  office_h2: office
  hall_h1: hall
novel:              # building types train and holdout never use: for reporting only
  corridor_n1: corridor
  openplan_n1: openplan
  lab_n1: lab
novel_tuning:       # the novel building types drawn anew: for tuning the expert on them (the SLAM
                    # maps of the first three are in slam_train; any one's as slam_NAME_CM, e.g.
                    # slam_openplan_t3_10); never in training data, never reported
  corridor_t1: corridor
  openplan_t1: openplan
  lab_t1: lab
  openplan_t2: openplan   # four more open-plan offices: the type the expert finds hardest
  openplan_t3: openplan
  openplan_t4: openplan
  openplan_t5: openplan
train_wide:         # spaces=train_wide_N: the 15 train spaces, then STYLE_wKK spaces of all six styles
                    # in turn (new names: never a holdout, novel, novel_tuning or slam one), a
                    # 1/slam_every share of them (every style in turn) as its SLAM-style map,
                    # slam_STYLE_wKK_CM, at the resolutions in turn; the first N (up to 105)
  styles: [home, office, hall, corridor, openplan, lab]
  per_style: 15
  slam_every: 3
  slam_resolutions: [0.05, 0.10]
slam:               # the SLAM-style corpora (neural_rmp/sim/slam.py): each space mapped by a
                    # simulated robot at each resolution (m), as slam_SPACE_CM; rotation, origin
                    # and artefacts drawn from the map's name
  spaces: [home_h1, home_h2, office_h1, office_h2, hall_h1,    # spaces=slam: for reporting
           corridor_n1, openplan_n1, lab_n1]
  tuning: [home_01, home_05, office_01, office_03, hall_01,    # spaces=slam_train: for tuning
           corridor_t1, openplan_t1, lab_t1]
  resolutions: [0.03, 0.05, 0.10]

# Expert data for the CPU profile: about 2,000 trajectories from the 15 train spaces at 64 x 64
# (docs/reference.md, "Data, labels, networks and training" at a 30th of the paper's size). Shared by generation and the training loader.
name: cpu
dir: data/${data.name}      # shards + manifest.json (relative paths: the working directory)
source: expert              # expert (generated when missing) | logs (imported recorded logs)
spaces: train               # train | slam_train | a list of names or ROS map .yaml paths (not holdout)
episodes_per_space: 134     # sampled start/goal pairs per space and round (all workers)
workers: 1                  # shards per space and round; run worker=0..workers-1 (Hydra -m)
worker: 0                   # this process's share of the episodes
round: 0                    # DAgger round (0: the expert's own data)
seed: 0
cars: 16                    # episodes driven side by side in one world
max_steps: 1000             # timeout of a generation episode, steps of rollout.dt
min_steps: 50               # shorter episodes are dropped (the authors drop < 200)
drop_outcomes: [collision]  # episodes ending so are dropped (DAgger rounds keep all)
min_path_length: 3.0        # m between start and goal along the path
start_heading: uniform      # uniform (the paper) | path | behind (facing away from the path)
n_jobs: auto                # processes writing shards (auto: every usable core; the shards are
                            # the same bytes for any count)
compression: null           # images: null | lzf | gzip
looks: 4                    # looks per space a shard's episodes are spread over: its own, plus
                            # looks - 1 other colour/texture/light styles (domain randomisation
                            # for the camera: docs/results.md, "The learned agents"; 1 = the paper's lighting-only
                            # randomisation; another value needs another data.dir)
turn_round: none            # none | maneuver: a car in a turn-round state (rollout.turn_round_angle
                            # off its waypoint, slower than turn_round_speed) drives a manoeuvre
                            # planned onto its path; its frames are labelled with the plan's
                            # command, and no augmentation makes such a state (another value needs
                            # another data.dir)
camera:
  width: 64                 # px
  height: 64                # px
  fov_horizontal: 118.6     # deg (the released agent's camera)
  fov_vertical: 106.9       # deg
  mount_x: 0.065            # m ahead of the rear axle
  mount_z: 0.228            # m above the floor
  renderer: tiny            # tiny | egl (falls back to tiny)
  views: [front]            # front | left | rear | right | yaw deg: views side by side in one
                            # image (H, W x views); [front, rear] sees what the car backs into
lighting:                   # one random light per episode (the paper's lighting randomisation)
  randomise: true
  ambient: [0.4, 0.8]       # TinyRenderer ambient coefficient range
  diffuse: [0.2, 0.6]       # diffuse coefficient range
  tint: 0.15                # each colour channel 1 - U(0, tint)
# Reading (neural_rmp.data.dataset.ShardDataset)
verify: size                # size | checksum: how shards are checked against the manifest
on_corrupt: fail            # fail | skip: a truncated or corrupt shard stops the run or is skipped
rounds: null                # DAgger rounds to read (null: all)
augment:                    # the paper's randomisation (docs/reference.md, "Data, labels, networks and training"), per sample
  enabled: true
  velocity_probability: 0.5
  velocity_scale: [0.0, 2.0]
  velocity_rotation: [0.0, 6.283185307179586]   # rad
  waypoint_probability: 0.5
  waypoint_rotation: [0.0, 6.283185307179586]   # rad
  image_probability: 0.5
  contrast: [0.5, 2.0]
  brightness: [-0.2, 0.2]   # in units of full scale
loader:
  batch_size: 64
  num_workers: 2
  val_fraction: 0.05        # of the expert episodes, held out for validation
  val_frames: null          # validate on this many of their frames (a fixed seeded sample;
                            # null: all); training is the same either way
  samples_per_epoch: null   # frames per training epoch (null: all expert training frames)

# The RMP head (the paper's): per control point 2 accelerations + 3 metric numbers.
name: rmp
net:
  _target_: neural_rmp.models.network.NavigationNet
  head: rmp                 # a registered head (neural_rmp.heads): rmp | rmp_obstacle | depth |
                            # depth_all | controls | your own
  backbone: small_cnn       # small_cnn (the authors' 64 x 64 scale) | resnet18 | resnet50 (paper)
  weights: null             # a local torchvision state-dict file for the backbone (no download)
  widths: [32, 64, 128, 256, 512]   # small_cnn channel widths
  metric: raw               # raw (the paper's text) | cholesky (always positive semi-definite) |
                            # log (the authors' released network: log-form targets)
  rmp_form: full            # older spelling of a head: head=rmp with obstacle is rmp_obstacle
  depth_sector: laser       # older spelling of a head: head=depth with all is depth_all (the
                            # scan and the expert's rear beams, expert.rear_sensing=map)
  inputs: [waypoint, local_velocity, yaw_rate]   # (+ steering) odometry encoders, 256 each
  beams: ${laser.beams}
  image_features: 512
  encoder: 256
  hidden: 640
module:
  _target_: neural_rmp.models.module.NavigationModule
  lr: 3.0e-4                # Adam (the authors' conventions)
  weight_decay: 0.0
  schedule: step            # step (StepLR below, the authors') | onecycle (per step: up to the
                            # peak lr over the warmup share, then down) | cosine (per step, lr
                            # down to lr/1000 by the last step)
  warmup: 0.3               # onecycle: share of all steps rising to the peak lr
  step_size: 1              # StepLR: every epoch ...
  gamma: 0.7                # ... times 0.7
  log_images_every: 1       # epochs between TensorBoard prediction pictures
  channels_last: false      # weights and images in the channels-last layout while fitting
                            # (same numbers; faster convolutions on most CPUs; docs/results.md, "Training speed")
  compile: false            # training and validation passes through torch.compile (same
                            # numbers to float rounding; docs/results.md, "Training speed")
  precision: fp32           # fp32 | bf16 (bf16 autocast, fp32 weights) | auto (a start-up probe
                            # times both on this network and batch and trains in the faster)

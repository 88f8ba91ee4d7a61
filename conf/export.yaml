# Export a checkpoint (python export_tensorrt.py ckpt=PATH): ONNX, parity check against torch on
# real shard frames, and a TensorRT engine where TensorRT is present (else the trtexec command).
defaults:
  - override hydra/job_logging: stdout
  - _self_

ckpt: null                # a train.py checkpoint (required)
out: null                 # the ONNX file (null: RUN/export/NAME.onnx in the checkpoint's run)
opset: 17                 # ONNX opset (17 parses on older Jetson TensorRT versions)
image_input: uint8        # uint8 | float32 (0-255 floats, for TensorRT without uint8 inputs)
parity:
  frames: 64              # real shard frames compared (0: skip the comparison)
  data_dir: null          # shards to take them from (null: the checkpoint's data.dir)
  atol: 1.0e-4            # |onnx - torch| <= atol + rtol |torch| on every prediction (label units)
  rtol: 1.0e-4
  controls_atol: 1.0e-4   # controls after the solve, m/s^2 and rad/s
tensorrt:
  build: auto             # auto (when tensorrt or trtexec is present) | off
  engine: null            # null: the ONNX file's name with .engine
  fp16: true
  min_batch: 1
  opt_batch: 1
  max_batch: 32
  workspace_mb: 1024

hydra:
  run:
    dir: outputs/export/${now:%Y-%m-%d}/${now:%H-%M-%S-%f}
  job:
    chdir: false

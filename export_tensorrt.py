"""Export a trained checkpoint to ONNX and (where TensorRT is present) a TensorRT engine.

    python export_tensorrt.py ckpt=runs/cpu_rmp/TIME/checkpoints/last.ckpt
    python export_tensorrt.py ckpt=PATH out=model.onnx tensorrt.fp16=false parity.frames=256

Writes the ONNX file (dynamic batch; named inputs image, waypoint, local_velocity, yaw_rate
[, steering] and output prediction; normalisation inside the graph; model metadata), checks the
graph, compares onnxruntime against torch on real shard frames (predictions and the controls
after the solve), then builds a TensorRT engine or prints the trtexec command for the target
and writes it as NAME.build_engine.sh next to the ONNX file. NAME.export.json holds what was
measured.
"""

from neural_rmp.cli.export_tensorrt import main

if __name__ == "__main__":
    main()

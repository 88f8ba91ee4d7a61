"""Export a trained checkpoint to ONNX and (where TensorRT is present) a TensorRT engine.

The command itself is neural_rmp/cli/export_tensorrt.py (installed as a console script too)."""

from neural_rmp.cli.export_tensorrt import main

if __name__ == "__main__":
    main()

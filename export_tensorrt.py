"""Export a trained checkpoint to ONNX and a TensorRT engine.

Not built yet: it needs trained checkpoints (issue 5) and the exporter (issue 7). It exits
with one line saying so and runs nothing.
"""

import sys

if __name__ == "__main__":
    print("export_tensorrt.py: not built yet — needs trained checkpoints (issue 5) and the "
          "ONNX/TensorRT exporter (issue 7); nothing was run.", file=sys.stderr)
    sys.exit(2)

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

from __future__ import annotations

import sys

import hydra
from omegaconf import DictConfig

from neural_rmp.config import config_dir, one_line


@hydra.main(config_path=str(config_dir()), config_name="export", version_base="1.3")
def main(cfg: DictConfig) -> None:
    from neural_rmp.config import ConfigError
    from neural_rmp.deploy.export import export
    from neural_rmp.models.checkpoint import CheckpointError
    from neural_rmp.runtime.model_file import ExportError

    try:
        summary = export(cfg)
    except (ConfigError, CheckpointError, ExportError) as exc:
        print(f"error: {one_line(exc)}", file=sys.stderr)
        sys.exit(2)
    if not summary["parity_ok"]:
        sys.exit(1)


if __name__ == "__main__":
    main()

"""Exported network files: reading and checking an ONNX file, its ``neural_rmp.*`` metadata,
an onnxruntime session and its input feeds.

The graph takes the camera image as uint8 (B, 3, H, W) and the odometry inputs the network was
trained with (float32, robot frame) and returns ``prediction`` in label units.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

OUTPUT = "prediction"
META_PREFIX = "neural_rmp."


class ExportError(ValueError):
    """An ONNX file or engine that cannot be used; the message names the file."""


def read_metadata(path: str | Path) -> dict[str, str]:
    """The ``neural_rmp.*`` metadata of an exported file (prefix removed)."""
    model = load_onnx(path)
    return {p.key[len(META_PREFIX):]: p.value for p in model.metadata_props
            if p.key.startswith(META_PREFIX)}


def load_onnx(path: str | Path):
    """The checked ONNX model at ``path``; a missing, damaged or foreign file is one
    ExportError naming it."""
    import onnx

    path = Path(path)
    if not path.is_file():
        raise ExportError(f"{path}: ONNX file does not exist")
    try:
        model = onnx.load(str(path))
        onnx.checker.check_model(model)
    except Exception as exc:
        raise ExportError(f"{path}: not a valid ONNX model ({type(exc).__name__}: "
                          f"{str(exc).strip().splitlines()[0] if str(exc).strip() else ''})"
                          ) from None
    if not any(p.key == META_PREFIX + "head" for p in model.metadata_props):
        raise ExportError(f"{path}: an ONNX model without neural_rmp metadata (not exported by "
                          "export_tensorrt.py)")
    return model


def onnx_session(path: str | Path, threads: int = 1):
    """An onnxruntime CPU session for an exported file (checked first)."""
    import onnxruntime as ort

    load_onnx(path)
    options = ort.SessionOptions()
    options.intra_op_num_threads = int(threads)
    options.inter_op_num_threads = 1
    return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])


def feeds(batch: dict[str, np.ndarray], session) -> dict[str, np.ndarray]:
    """onnxruntime inputs from a batch (images uint8 (B, H, W, 3) or (B, 3, H, W)), in the
    dtypes the session's inputs declare."""
    out = {}
    for spec in session.get_inputs():
        name = spec.name
        if name == "image":
            image = batch["images"] if "images" in batch else batch["image"]
            if image.shape[-1] == 3:
                image = image.transpose(0, 3, 1, 2)
            dtype = np.uint8 if spec.type == "tensor(uint8)" else np.float32
            out[name] = np.ascontiguousarray(image).astype(dtype)
        else:
            out[name] = np.ascontiguousarray(batch[name], dtype=np.float32)
    return out

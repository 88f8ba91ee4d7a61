"""Exported network files: reading and checking an ONNX file, its ``neural_rmp.*`` metadata,
an onnxruntime session and its input feeds.

The graph takes the camera image as uint8 (B, 3, H, W) and the odometry inputs the network was
trained with (float32, robot frame) and returns ``prediction`` in label units.

The metadata is read by a small protobuf reader of our own (:func:`read_metadata`), so the car
needs neither the ``onnx`` package nor onnxruntime to read it (a TensorRT-only Jetson). Where
``onnx`` is installed, :func:`load_onnx` also runs its checker. Runs on Python >= 3.8.
"""

from __future__ import annotations

import mmap
from pathlib import Path

import numpy as np

OUTPUT = "prediction"
META_PREFIX = "neural_rmp."
METADATA_FIELD = 14  # ModelProto.metadata_props: repeated StringStringEntryProto {key=1, value=2}


class ExportError(ValueError):
    """An ONNX file or engine that cannot be used; the message names the file."""


class _ProtobufError(ValueError):
    """Bytes that are not a well-formed protobuf message."""


def _varint(buf, pos: int) -> tuple[int, int]:
    """The base-128 varint at ``pos`` and the position after it."""
    value = shift = 0
    while True:
        if pos >= len(buf) or shift > 63:
            raise _ProtobufError("truncated varint")
        byte = buf[pos]
        pos += 1
        value |= (byte & 0x7F) << shift
        if byte < 0x80:
            return value, pos
        shift += 7


def _fields(buf, start: int, end: int):
    """(field number, wire type, value) of each field in ``buf[start:end]``; a length-delimited
    value is the (start, end) of its bytes."""
    pos = start
    while pos < end:
        key, pos = _varint(buf, pos)
        number, wire = key >> 3, key & 7
        if number == 0:
            raise _ProtobufError("field number 0")
        if wire == 0:
            value, pos = _varint(buf, pos)
        elif wire == 1:
            value, pos = None, pos + 8
        elif wire == 5:
            value, pos = None, pos + 4
        elif wire == 2:
            length, pos = _varint(buf, pos)
            value, pos = (pos, pos + length), pos + length
        else:
            raise _ProtobufError(f"wire type {wire}")
        if pos > end:
            raise _ProtobufError("a field runs past the end")
        yield number, wire, value


def _metadata_props(buf) -> list[tuple[str, str]]:
    """The (key, value) pairs of an ONNX ModelProto's ``metadata_props``, in file order."""
    out = []
    for number, wire, value in _fields(buf, 0, len(buf)):
        if number != METADATA_FIELD or wire != 2:
            continue
        entry = {1: "", 2: ""}
        for sub, sub_wire, span in _fields(buf, *value):
            if sub in entry and sub_wire == 2:
                entry[sub] = bytes(buf[span[0]:span[1]]).decode("utf-8")
        out.append((entry[1], entry[2]))
    return out


def read_metadata(path: str | Path) -> dict[str, str]:
    """The ``neural_rmp.*`` metadata of an exported ONNX file (prefix removed); a missing,
    damaged or foreign file is one ExportError naming it. Needs no ONNX package."""
    path = Path(path)
    if not path.is_file():
        raise ExportError(f"{path}: ONNX file does not exist")
    try:
        with open(path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as buf:
            props = _metadata_props(buf)
    except (_ProtobufError, UnicodeDecodeError, ValueError, OSError) as exc:
        raise ExportError(f"{path}: not a valid ONNX model ({type(exc).__name__}: {exc})"
                          ) from None
    meta = {k[len(META_PREFIX):]: v for k, v in props if k.startswith(META_PREFIX)}
    if "head" not in meta:
        raise ExportError(f"{path}: an ONNX model without neural_rmp metadata (not exported by "
                          "export_tensorrt.py)")
    return meta


def load_onnx(path: str | Path):
    """The checked ONNX model at ``path`` (needs the ``onnx`` package); a missing, damaged or
    foreign file is one ExportError naming it."""
    import onnx

    read_metadata(path)
    try:
        model = onnx.load(str(path))
        onnx.checker.check_model(model)
    except Exception as exc:
        raise ExportError(f"{path}: not a valid ONNX model ({type(exc).__name__}: "
                          f"{str(exc).strip().splitlines()[0] if str(exc).strip() else ''})"
                          ) from None
    return model


def onnx_session(path: str | Path, threads: int = 1):
    """An onnxruntime CPU session for an exported file (its metadata checked first)."""
    try:
        import onnxruntime as ort
    except ImportError:
        raise ExportError(f"{path}: running an ONNX file needs the onnxruntime package "
                          "(pip install onnxruntime, or NVIDIA's onnxruntime-gpu on a Jetson)"
                          ) from None
    read_metadata(path)
    options = ort.SessionOptions()
    options.intra_op_num_threads = int(threads)
    options.inter_op_num_threads = 1
    try:
        return ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
    except Exception as exc:
        raise ExportError(f"{path}: not a valid ONNX model ({type(exc).__name__}: "
                          f"{str(exc).strip().splitlines()[0] if str(exc).strip() else ''})"
                          ) from None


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

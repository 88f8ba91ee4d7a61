"""Exported network files: reading and checking an ONNX file, its ``neural_rmp.*`` metadata,
an onnxruntime session and its input feeds.

The graph takes the camera image as uint8 (B, 3, H, W) and the odometry inputs the network was
trained with (float32, robot frame) and returns ``prediction`` in label units.

The metadata is read by a small protobuf reader of our own (:func:`read_metadata`), so the car
needs neither the ``onnx`` package nor onnxruntime to read it (a TensorRT-only Jetson). Where
``onnx`` is installed, :func:`load_onnx` also runs its checker. The metadata is data from
outside: each entry's length is checked before it is decoded (``neural_rmp.limits``), and each
entry a runtime reads must hold its type (:func:`check_metadata`). Runs on Python >= 3.8.
"""

from __future__ import annotations

import json
import math
import mmap
from pathlib import Path

import numpy as np

from neural_rmp.limits import (
    MAX_METADATA_BYTES,
    MAX_METADATA_ENTRY_BYTES,
    InputTooLarge,
    UnsafeYAML,
    load_yaml,
)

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
    """The (key, value) pairs of an ONNX ModelProto's ``metadata_props``, in file order; each
    entry's length is checked against the limits before its bytes are decoded."""
    out = []
    total = 0
    for number, wire, value in _fields(buf, 0, len(buf)):
        if number != METADATA_FIELD:
            continue
        if wire != 2:
            raise _ProtobufError(f"a metadata_props entry of wire type {wire} (not a message)")
        entry = {1: "", 2: ""}
        for sub, sub_wire, span in _fields(buf, *value):
            if sub not in entry:
                continue
            if sub_wire != 2:
                raise _ProtobufError(f"a metadata_props key or value of wire type {sub_wire} "
                                     "(not a string)")
            size = span[1] - span[0]
            total += size
            if size > MAX_METADATA_ENTRY_BYTES or total > MAX_METADATA_BYTES:
                raise InputTooLarge(f"metadata over the limit ({size:,} bytes in one entry, "
                                    f"{total:,} so far; at most {MAX_METADATA_ENTRY_BYTES:,} an "
                                    f"entry and {MAX_METADATA_BYTES:,} in all)")
            entry[sub] = bytes(buf[span[0]:span[1]]).decode("utf-8")
        out.append((entry[1], entry[2]))
    return out


# neural_rmp.* metadata a runtime reads, with the JSON type each must hold ("yaml": a YAML
# mapping; "str": text)
METADATA_TYPES = {"head": "str", "inputs": list, "label_shape": list, "camera": dict,
                  "laser_angles": list, "normalisation": dict, "config": "yaml"}


def check_metadata(meta: dict[str, str], path: Path) -> None:
    """ExportError naming the file when a required entry is missing or not of its type (JSON
    lists and objects, a YAML mapping without aliases, numbers finite)."""
    missing = [k for k in METADATA_TYPES if k not in meta]
    if missing:
        raise ExportError(f"{path}: neural_rmp metadata lacks {', '.join(missing)}")
    for key, kind in METADATA_TYPES.items():
        text = meta[key]
        if kind == "str":
            continue
        try:
            value = (load_yaml(text, f"{path}: metadata {key}") if kind == "yaml"
                     else json.loads(text))
        except UnsafeYAML as exc:
            raise ExportError(str(exc)) from None
        except ValueError as exc:  # json.JSONDecodeError and yaml's errors
            raise ExportError(f"{path}: metadata {key} is not valid "
                              f"{'YAML' if kind == 'yaml' else 'JSON'} ({exc})") from None
        except Exception as exc:  # yaml.YAMLError is not a ValueError
            raise ExportError(f"{path}: metadata {key} is not valid YAML ({exc})") from None
        wanted = dict if kind == "yaml" else kind
        if not isinstance(value, wanted):
            raise ExportError(f"{path}: metadata {key} must be a JSON "
                              f"{'mapping' if wanted is dict else 'list'}, got "
                              f"{type(value).__name__}")
    if not all(isinstance(v, str) for v in json.loads(meta["inputs"])):
        raise ExportError(f"{path}: metadata inputs must be a list of input names")
    angles = json.loads(meta["laser_angles"])
    if not all(isinstance(a, (int, float)) and not isinstance(a, bool) and math.isfinite(a)
               for a in angles):
        raise ExportError(f"{path}: metadata laser_angles must be finite numbers (rad)")


def read_metadata(path: str | Path) -> dict[str, str]:
    """The ``neural_rmp.*`` metadata of an exported ONNX file (prefix removed); a missing,
    damaged or foreign file is one ExportError naming it. Needs no ONNX package."""
    path = Path(path)
    if not path.is_file():
        raise ExportError(f"{path}: ONNX file does not exist")
    try:
        with open(path, "rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as buf:
            props = _metadata_props(buf)
    except InputTooLarge as exc:
        raise ExportError(f"{path}: {exc}") from None
    except (_ProtobufError, UnicodeDecodeError, ValueError, OSError) as exc:
        raise ExportError(f"{path}: not a valid ONNX model ({type(exc).__name__}: {exc})"
                          ) from None
    meta = {k[len(META_PREFIX):]: v for k, v in props if k.startswith(META_PREFIX)}
    if "head" not in meta:
        raise ExportError(f"{path}: an ONNX model without neural_rmp metadata (not exported by "
                          "export_tensorrt.py)")
    check_metadata(meta, path)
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

"""``export(cfg)``: the steps of ``export_tensorrt.py`` — ONNX, parity, TensorRT (or its
command), and ``export.json`` with what was measured."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from omegaconf import DictConfig

from neural_rmp.camera_views import camera_image_shape
from neural_rmp.config import ConfigError
from neural_rmp.deploy.onnx_export import export_onnx, parity
from neural_rmp.deploy.tensorrt import (
    EngineSpec,
    backend,
    build_engine,
    trtexec_command,
    write_build_script,
)
from neural_rmp.io import write_json
from neural_rmp.models.checkpoint import LoadedNetwork, load_network
from neural_rmp.ranges import check_ranges
from neural_rmp.runtime.model_file import ExportError


def onnx_path(cfg: DictConfig, loaded: LoadedNetwork) -> Path:
    if cfg.out is not None:
        return Path(str(cfg.out))
    run = loaded.path.parent.parent
    return run / "export" / f"{loaded.cfg.name}_{loaded.path.stem}.onnx"


def parity_frames(cfg: DictConfig, loaded: LoadedNetwork, count: int) -> dict[str, np.ndarray]:
    """``count`` stored frames spread over the shards (no augmentation), with their state."""
    from neural_rmp.data.dataset import ShardDataset
    from neural_rmp.data.shards import ShardError
    from neural_rmp.rmp.expert import Expert

    directory = Path(str(cfg.parity.data_dir or loaded.cfg.data.dir))
    try:
        dataset = ShardDataset(directory, Expert.from_config(loaded.cfg))
    except (ShardError, FileNotFoundError, OSError) as exc:
        raise ConfigError(f"config key parity.data_dir: no shards to compare on in {directory} "
                          f"({exc}); give parity.data_dir=DIR or parity.frames=0") from None
    index = np.linspace(0, len(dataset) - 1, min(count, len(dataset))).round().astype(int)
    batch = dataset.read(index)
    dataset.close()
    return batch


def engine_spec(cfg: DictConfig, loaded: LoadedNetwork) -> EngineSpec:
    height, width, _ = camera_image_shape(loaded.cfg.data.camera)
    sizes = {"waypoint": (2,), "local_velocity": (2,), "yaw_rate": (), "steering": ()}
    shapes = {"image": (3, height, width),
              **{name: sizes[name] for name in loaded.net.inputs}}
    t = cfg.tensorrt
    return EngineSpec(shapes, int(t.min_batch), int(t.opt_batch), int(t.max_batch),
                      bool(t.fp16), int(t.workspace_mb))


def export(cfg: DictConfig) -> dict:
    check_ranges(cfg, "export")
    if cfg.ckpt is None:
        raise ConfigError("config key ckpt: give the checkpoint to export (ckpt=PATH)")
    loaded = load_network(str(cfg.ckpt))
    path = export_onnx(loaded, onnx_path(cfg, loaded), int(cfg.opset), str(cfg.image_input))
    print(f"onnx: {path} (opset {int(cfg.opset)}, head {loaded.net.head}, checked)")
    summary: dict = {"checkpoint": str(loaded.path.resolve()), "onnx": str(path.resolve()),
                     "opset": int(cfg.opset), "head": loaded.net.head, "parity_ok": True}
    frames = int(cfg.parity.frames)
    if frames > 0:
        p = parity(path, loaded, parity_frames(cfg, loaded, frames), float(cfg.parity.atol),
                   float(cfg.parity.rtol), float(cfg.parity.controls_atol))
        summary["parity"] = vars(p) | {"ok": p.ok}
        summary["parity_ok"] = p.ok
        verdict = "within" if p.ok else "OUTSIDE"
        print(f"parity on {p.frames} shard frames: prediction max |diff| "
              f"{p.prediction_max_abs:.2e} (rel {p.prediction_max_rel:.2e}), controls max "
              f"|diff| {p.controls_max_abs:.2e} — {verdict} the tolerances (atol "
              f"{p.tolerance_abs:g}, rtol {p.tolerance_rel:g}, controls {p.controls_tolerance:g})")
    spec = engine_spec(cfg, loaded)
    engine = Path(str(cfg.tensorrt.engine)) if cfg.tensorrt.engine else path.with_suffix(".engine")
    summary["trtexec"] = trtexec_command(path, engine, spec)
    which = backend() if str(cfg.tensorrt.build) == "auto" else None
    if str(cfg.tensorrt.build) not in ("auto", "off"):
        raise ConfigError(f"config key tensorrt.build must be auto or off; got "
                          f"{cfg.tensorrt.build!r}")
    if which is not None:
        try:
            build_engine(path, engine, spec)
        except RuntimeError as exc:
            raise ExportError(str(exc)) from None
        summary["engine"] = str(engine.resolve())
        print(f"tensorrt engine ({which}, {'fp16' if spec.fp16 else 'fp32'}): {engine}")
    else:
        script = write_build_script(path, engine, spec)
        summary["build_script"] = str(script.resolve())
        print(f"tensorrt: not available here; on the target run {script} or: "
              f"{summary['trtexec']}")
    write_json(path.with_name(path.stem + ".export.json"), summary)
    return summary

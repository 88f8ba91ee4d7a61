"""A trained network as an ONNX graph: export, check, parity against torch, model metadata.

The graph takes the camera image as uint8 (B, 3, H, W) and the odometry inputs the network was
trained with (float32: ``waypoint`` (B, 2) m, ``local_velocity`` (B, 2) m/s, ``yaw_rate`` (B,)
rad/s, optionally ``steering`` (B,) rad; robot frame) and returns ``prediction`` in label
units (input and label normalisation are inside the graph). The batch is dynamic. The
pull-back solve stays outside the graph
(:func:`neural_rmp.heads.solve`).
The legacy TorchScript exporter is used so that older TensorRT versions (Jetson) parse it.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf
from torch import nn

from neural_rmp.camera_views import camera_image_shape
from neural_rmp.io import atomic_path
from neural_rmp.models.build import depth_angles
from neural_rmp.models.checkpoint import LoadedNetwork
from neural_rmp.models.network import NavigationNet
from neural_rmp.runtime.model_file import (
    META_PREFIX,
    OUTPUT,
    ExportError,
    feeds,
    onnx_session,
)


class ExportedNetwork(nn.Module):
    """NavigationNet with positional inputs and physical (label-unit) outputs."""

    def __init__(self, net: NavigationNet) -> None:
        super().__init__()
        self.net = net
        self.input_names = ("image", *net.inputs)

    def forward(self, image: torch.Tensor, *odometry: torch.Tensor) -> torch.Tensor:
        batch = {"image": image, **dict(zip(self.net.inputs, odometry, strict=True))}
        return self.net.physical(self.net(batch))


IMAGE_DTYPES = {"uint8": torch.uint8, "float32": torch.float32}


def example_inputs(net: NavigationNet, image_size: tuple[int, int], batch: int = 2,
                   image_dtype: str = "uint8") -> tuple[torch.Tensor, ...]:
    """Zero inputs of the exported graph; ``image_dtype`` float32 takes 0–255 floats (for
    TensorRT versions without uint8 inputs)."""
    h, w = image_size
    sizes = {"waypoint": (batch, 2), "local_velocity": (batch, 2), "yaw_rate": (batch,),
             "steering": (batch,)}
    return (torch.zeros(batch, 3, h, w, dtype=IMAGE_DTYPES[image_dtype]),
            *(torch.zeros(sizes[name]) for name in net.inputs))


def metadata(loaded: LoadedNetwork) -> dict[str, str]:
    """What a runtime needs besides the graph: head, shapes, camera, laser, vehicle, config."""
    from neural_rmp.data.shards import code_version

    cfg = loaded.cfg
    net = loaded.net
    stats = {name: value.tolist() for name, value in net.named_buffers()
             if "." not in name and name.endswith(("_mean", "_std"))}
    return {
        "head": net.head,
        "label_shape": json.dumps(list(net.label_shape)),
        "inputs": json.dumps(["image", *net.inputs]),
        "output": OUTPUT,
        "metric": net.metric,
        "camera": json.dumps(OmegaConf.to_container(cfg.data.camera, resolve=True)),
        "laser_angles": json.dumps(depth_angles(cfg).tolist()),  # the depth head's bearings
        "vehicle": str(cfg.vehicle.name),
        "normalisation": json.dumps(stats),
        "checkpoint": str(loaded.path.resolve()),
        "epoch": str(loaded.epoch),
        "code_version": code_version(),
        "config": OmegaConf.to_yaml(cfg, resolve=True),
    }


def export_onnx(loaded: LoadedNetwork, path: str | Path, opset: int = 17,
                image_dtype: str = "uint8") -> Path:
    """Write the network of ``loaded`` as ONNX (atomically) and check the graph."""
    import onnx

    if image_dtype not in IMAGE_DTYPES:
        raise ExportError(f"image input dtype must be one of {', '.join(IMAGE_DTYPES)}; got "
                          f"{image_dtype!r}")
    path = Path(path)
    wrapper = ExportedNetwork(loaded.net.cpu().eval())
    inputs = example_inputs(loaded.net, camera_image_shape(loaded.cfg.data.camera)[:2],
                            image_dtype=image_dtype)
    names = list(wrapper.input_names)
    dynamic = {name: {0: "batch"} for name in [*names, OUTPUT]}
    with atomic_path(path) as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore", category=DeprecationWarning)  # the legacy exporter
        warnings.simplefilter("ignore", category=torch.jit.TracerWarning)
        torch.onnx.export(wrapper, inputs, str(tmp), input_names=names, output_names=[OUTPUT],
                          dynamic_axes=dynamic, opset_version=int(opset), dynamo=False,
                          do_constant_folding=True)
        model = onnx.load(str(tmp))
        for key, value in metadata(loaded).items():
            entry = model.metadata_props.add()
            entry.key, entry.value = META_PREFIX + key, value
        model.producer_name = "neural_rmp"
        onnx.checker.check_model(model)
        onnx.save(model, str(tmp))
    return path


@dataclass
class Parity:
    """Largest differences between onnxruntime and torch on the same frames; ``within``:
    every prediction satisfies |onnx − torch| ≤ abs + rel · |torch| (numpy.allclose's rule)."""

    frames: int
    prediction_max_abs: float
    prediction_max_rel: float
    within: bool
    controls_max_abs: float
    tolerance_abs: float
    tolerance_rel: float
    controls_tolerance: float

    @property
    def ok(self) -> bool:
        return self.within and self.controls_max_abs <= self.controls_tolerance


def parity(path: str | Path, loaded: LoadedNetwork, batch: dict[str, np.ndarray],
           tolerance_abs: float, tolerance_rel: float, controls_tolerance: float) -> Parity:
    """Run the ONNX file and the torch network on ``batch`` (dataset frames) and compare the
    predictions (label units) and the controls after the solve (m/s², rad/s)."""
    from neural_rmp import heads
    from neural_rmp.rmp.expert import Expert

    session = onnx_session(path)
    names = [i.name for i in session.get_inputs()]
    inputs = feeds(batch, session)
    from_onnx = session.run([OUTPUT], inputs)[0].astype(np.float64)
    wrapper = ExportedNetwork(loaded.net.cpu().eval())
    with torch.inference_mode():
        from_torch = wrapper(*(torch.from_numpy(inputs[n]) for n in names)).double().numpy()
    diff = np.abs(from_onnx - from_torch)
    rel = diff / np.maximum(np.abs(from_torch), 1e-6)
    within = bool((diff <= tolerance_abs + tolerance_rel * np.abs(from_torch)).all())
    expert = Expert.from_config(loaded.cfg)
    angles = depth_angles(loaded.cfg)
    laser = (np.cos(angles), np.sin(angles), np.asarray(expert.vehicle.laser_mount, float))
    odometry = {k: np.asarray(batch[k], float) for k in ("steering", "yaw_rate",
                                                         "local_velocity", "waypoint")}
    controls = [heads.solve(loaded.net.spec, expert, p, odometry["steering"],
                            odometry["yaw_rate"], odometry["local_velocity"],
                            odometry["waypoint"], laser)
                for p in (from_onnx, from_torch)]
    return Parity(len(from_torch), float(diff.max()), float(rel.max()), within,
                  float(np.abs(controls[0] - controls[1]).max()), tolerance_abs, tolerance_rel,
                  controls_tolerance)

"""Deployment speed: network latency at batch 1 (torch, onnxruntime, TensorRT where present)
per backbone and image size, and the full control loop of the cpu profile.

    python benchmarks/deploy.py [--quick] [--json PATH]

Latency: median of repeated single-image calls with 2 threads (torch.set_num_threads(2);
onnxruntime intra-op 2), the rmp head, untrained weights (latency does not depend on them).
Control loop: render (TinyRenderer, 64²) → ONNX network → the expert's pull-back solve →
speed and steering commands, one car in home_h1, the `cpu` profile's network (small CNN 64²);
target ≥ 25 Hz on 2 CPU cores (the paper closes the loop at 25 Hz). TensorRT rows appear only
where the tensorrt package and a GPU are present (FP16).
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import common
import numpy as np
import torch
from omegaconf import OmegaConf, open_dict

from neural_rmp.config import compose
from neural_rmp.deploy.onnx_export import ExportedNetwork, export_onnx
from neural_rmp.models.build import build_net
from neural_rmp.models.checkpoint import LoadedNetwork
from neural_rmp.runtime.controller import Controller
from neural_rmp.runtime.model_file import onnx_session

FULL = (("small_cnn", 64), ("small_cnn", 128), ("resnet18", 64), ("resnet18", 224),
        ("resnet50", 224))
QUICK = (("small_cnn", 64), ("resnet18", 64))


def untrained(backbone: str, size: int, directory: Path) -> LoadedNetwork:
    cfg = compose("train", ["experiment=cpu", f"model.net.backbone={backbone}",
                            f"data.camera.width={size}", f"data.camera.height={size}"])
    with open_dict(cfg):
        cfg.output_dir = str(directory)
    cfg = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    torch.manual_seed(0)
    net = build_net(cfg)
    net.stats_ready.fill_(True)
    return LoadedNetwork(net.eval(), cfg, directory / "untrained.ckpt", 0, 0)


def inputs(size: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
    return {"image": rng.integers(0, 255, (1, 3, size, size), dtype=np.uint8),
            "waypoint": rng.normal(size=(1, 2)).astype(np.float32),
            "local_velocity": rng.normal(size=(1, 2)).astype(np.float32),
            "yaw_rate": rng.normal(size=1).astype(np.float32)}


def latencies(loaded: LoadedNetwork, size: int, path: Path, quick: bool) -> dict[str, float]:
    rng = np.random.default_rng(0)
    feed = inputs(size, rng)
    wrapper = ExportedNetwork(loaded.net)
    args = [torch.from_numpy(feed[n]) for n in wrapper.input_names]
    t = 0.3 if quick else 1.5

    def run_torch():
        with torch.inference_mode():
            wrapper(*args)

    out = {"torch_ms": 1e3 / common.rate(run_torch, 1, t, 3)}
    export_onnx(loaded, path)
    session = onnx_session(path, threads=2)
    out["onnxruntime_ms"] = 1e3 / common.rate(lambda: session.run(["prediction"], feed), 1, t, 3)
    try:
        import tensorrt  # noqa: F401

        from neural_rmp.deploy.export import engine_spec
        from neural_rmp.deploy.tensorrt import build_engine
        from neural_rmp.runtime.predictors import TensorRTPredictor

        if torch.cuda.is_available():
            cfg = compose("export", [])
            engine = build_engine(path, path.with_suffix(".engine"), engine_spec(cfg, loaded))
            predictor = TensorRTPredictor(engine)
            out["tensorrt_fp16_ms"] = 1e3 / common.rate(lambda: predictor(feed), 1, t, 3)
    except ImportError:
        pass
    return out


def control_loop_rate(loaded: LoadedNetwork, path: Path, quick: bool) -> dict[str, float]:
    from neural_rmp.sim.spaces import registry
    from neural_rmp.sim.world.sensors import Camera, CameraParams
    from neural_rmp.sim.world.world import World

    export_onnx(loaded, path)
    controller = Controller.from_file(path, rate_hz=25.0, threads=2)
    space = registry()["home_h1"]
    free = space.floorplan.cell_to_world(np.argwhere(space.floorplan.grid == 0))
    rng = np.random.default_rng(1)
    poses = free[rng.integers(len(free), size=64)]
    with World.from_space(space) as world:
        camera = Camera(world, CameraParams(**controller.camera))
        k = iter(range(10**9))

        def loop():
            i = next(k) % 64
            image = camera.render(float(poses[i, 0]), float(poses[i, 1]), 0.3 * i)
            controller.step(image, 0.4, 0.05, 0.1, np.array([1.5, 0.4]))

        hz = common.rate(loop, 1, 0.5 if quick else 3.0, 3)
    timing = controller.timing.summary()
    return {"control_loop_hz": hz, "network_ms": timing["network"]["p50_ms"],
            "solve_ms": timing["solve"]["p50_ms"]}


def main() -> None:
    args = common.parser(__doc__.splitlines()[0]).parse_args()
    torch.set_num_threads(2)
    scratch = Path(tempfile.mkdtemp(prefix="neural_rmp_bench_deploy_"))
    rows, measured = [], []
    try:
        for backbone, size in (QUICK if args.quick else FULL):
            loaded = untrained(backbone, size, scratch)
            t = latencies(loaded, size, scratch / f"{backbone}_{size}.onnx", args.quick)
            measured.append({"backbone": backbone, "image": size, **t})
            rows.append([backbone, f"{size}²", f"{t['torch_ms']:.2f}",
                         f"{t['onnxruntime_ms']:.2f}",
                         f"{t['tensorrt_fp16_ms']:.3f}" if "tensorrt_fp16_ms" in t else "—"])
        loop = control_loop_rate(untrained("small_cnn", 64, scratch), scratch / "loop.onnx",
                                 args.quick)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    print("network latency at batch 1, ms (2 threads; rmp head)")
    common.print_table(["backbone", "image", "torch", "onnxruntime", "TensorRT FP16"], rows)
    print(f"\ncontrol loop (render 64² → ONNX → solve → command), cpu profile: "
          f"{loop['control_loop_hz']:.1f} Hz (target ≥ 25 Hz); network {loop['network_ms']:.2f}"
          f" ms, solve {loop['solve_ms']:.2f} ms (medians)")
    common.write_json(args.json, {"command": common.command_line(), "env": common.environment(),
                                  "latency": measured, "control_loop": loop})


if __name__ == "__main__":
    main()

"""A soak of the car's control loop: ``runtime.Controller`` at 25 Hz on an exported cpu rmp head
for many steps, with faults injected at random, checking that no exception escapes, that
every fault is the safe command with its reason, and that memory does not grow.

    python benchmarks/soak.py [--quick] [--json PATH] [--steps N] [--onnx FILE]
                              [--fault-rate P] [--seed S]

The head: ``--onnx``, or the cpu experiment's network (small CNN, front + rear 64 x 64 views)
trained for a few batches on a tiny dataset and exported (its driving is not the point; its
size and graph are the cpu head's). The controller runs on a simulated clock that advances one
control period per step (so a 100,000-step soak takes minutes, not 67 min), while each step's
own latency and the deadline are real time. A step is faulty with probability ``--fault-rate``
(default 0.1), its kind drawn uniformly from:

- ``nan_input``: speed, steering, yaw rate or a waypoint coordinate NaN or infinite;
- ``out_of_range``: |speed| > 5 m/s, steering past its limit, yaw rate > 10 rad/s or a
  waypoint 1 km away;
- ``stale_frame``: an image captured 0.5 s before the step;
- ``malformed_image``: no image, a float image, the wrong size or channel count;
- ``network_raises``: the predictor raises;
- ``network_nan``: the predictor returns NaN;
- ``network_stalls``: the predictor sleeps past the deadline (40 ms).

Memory: RSS (/proc/self/statm) and tracemalloc's traced bytes after a warm-up of 2,000 steps
and at the end. Latency: p50 / p99 / max of ``Controller.step`` over all steps, and over the
clean steps alone.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import time
import tracemalloc
import warnings
from collections import Counter
from pathlib import Path

import common
import numpy as np

KINDS = ("nan_input", "out_of_range", "stale_frame", "malformed_image", "network_raises",
         "network_nan", "network_stalls")
# the reason's kind (the text before its first colon) each fault must give
REASONS = {"nan_input": "input", "out_of_range": "input", "stale_frame": "stale frame",
           "malformed_image": "input", "network_raises": "error", "network_nan": "not finite",
           "network_stalls": "deadline"}
WARM_UP = 2000


def cpu_head(scratch: Path) -> Path:
    """The cpu experiment's rmp network, trained a few batches on tiny data, exported."""
    from omegaconf import open_dict

    from neural_rmp.config import compose
    from neural_rmp.data.generate import generate
    from neural_rmp.deploy.export import export
    from neural_rmp.training.run import train

    data = ["data=tiny", "data.camera.views=[front,rear]", f"data.dir={scratch / 'data'}"]
    generate(compose("generate", data))
    cfg = compose("train", ["experiment=cpu", "model=rmp", *data,
                            f"paths.runs_dir={scratch / 'runs'}", "trainer.max_epochs=1",
                            "trainer.limit_train_batches=4", "trainer.limit_val_batches=2",
                            "dagger=off", "callbacks.closed_loop.enabled=false"])
    with open_dict(cfg):
        cfg.output_dir = str(scratch / "runs" / "cpu_rmp")
    _, objects = train(cfg)
    out = scratch / "cpu_rmp.onnx"
    export_cfg = compose("export", [f"ckpt={objects['checkpoints'] / 'last.ckpt'}",
                                    f"out={out}", "tensorrt.build=off", "parity.frames=0"])
    with open_dict(export_cfg):
        export_cfg.output_dir = str(scratch)
    export(export_cfg)
    return out


class FaultyPredictor:
    """The exported network, made to raise, return NaN or stall when told to."""

    def __init__(self, predictor, stall_s: float) -> None:
        self.predictor = predictor
        self.stall_s = stall_s
        self.fault: str | None = None

    def __call__(self, batch):
        if self.fault == "network_raises":
            raise RuntimeError("injected: the network failed")
        out = self.predictor(batch)
        if self.fault == "network_nan":
            out = np.full_like(np.asarray(out, dtype=np.float64), np.nan)
        if self.fault == "network_stalls":
            time.sleep(self.stall_s)
        return out


def rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def inputs(kind: str | None, rng: np.random.Generator, images: list[np.ndarray], now: float,
           shape: tuple[int, ...]) -> dict:
    """One step's inputs, broken as ``kind`` says (None: clean)."""
    step = {"image": images[int(rng.integers(len(images)))], "speed": float(rng.uniform(0, 1)),
            "steering": float(rng.uniform(-0.2, 0.2)), "yaw_rate": float(rng.uniform(-1, 1)),
            "waypoint": np.array([rng.uniform(0.5, 2.0), rng.uniform(-0.5, 0.5)]),
            "image_time": now - 0.02}
    bad = [np.nan, np.inf, -np.inf][int(rng.integers(3))]
    if kind == "nan_input":
        key = ["speed", "steering", "yaw_rate", "waypoint"][int(rng.integers(4))]
        if key == "waypoint":
            step["waypoint"] = np.array([bad, 0.5])
        else:
            step[key] = bad
    elif kind == "out_of_range":
        key = ["speed", "steering", "yaw_rate", "waypoint"][int(rng.integers(4))]
        step.update({"speed": {"speed": 7.5}, "steering": {"steering": 1.2},
                     "yaw_rate": {"yaw_rate": 25.0},
                     "waypoint": {"waypoint": np.array([1000.0, 0.0])}}[key])
    elif kind == "stale_frame":
        step["image_time"] = now - 0.5
    elif kind == "malformed_image":
        h, w, _ = shape
        step["image"] = [None, np.zeros(shape, np.float32), np.zeros((h, w // 2, 3), np.uint8),
                         np.zeros((h, w), np.uint8)][int(rng.integers(4))]
    return step


def soak(onnx: Path, steps: int, fault_rate: float, seed: int) -> dict:
    from neural_rmp.camera_views import camera_image_shape
    from neural_rmp.runtime.controller import Controller
    from neural_rmp.runtime.model_file import read_metadata
    from neural_rmp.runtime.predictors import OnnxPredictor

    rate_hz = 25.0
    clock = {"now": 0.0}
    predictor = FaultyPredictor(OnnxPredictor(onnx, 1), stall_s=1.25 / rate_hz)
    ctl = Controller(predictor, read_metadata(onnx), rate_hz, clock=lambda: clock["now"])
    shape = camera_image_shape(ctl.camera)
    rng = np.random.default_rng(seed)
    images = [rng.integers(0, 256, shape, dtype=np.uint8) for _ in range(16)]
    latency = np.zeros(steps)
    clean = np.zeros(steps, bool)
    injected: Counter[str] = Counter()
    wrong: list[str] = []
    escaped: list[str] = []
    unexpected_safe = 0
    memory = {}
    tracemalloc.start()
    for k in range(steps):
        if k == WARM_UP:
            memory["start"] = {"rss_bytes": rss_bytes(),
                               "traced_bytes": tracemalloc.get_traced_memory()[0]}
        clock["now"] += 1.0 / rate_hz
        kind = KINDS[int(rng.integers(len(KINDS)))] if rng.random() < fault_rate else None
        step = inputs(kind, rng, images, clock["now"], shape)
        predictor.fault = kind
        start = time.perf_counter()
        try:
            command = ctl.step(step["image"], step["speed"], step["steering"],
                               step["yaw_rate"], step["waypoint"], step["image_time"])
        except Exception as exc:  # the loop must never raise: recorded as the failure it is
            escaped.append(f"step {k} ({kind}): {type(exc).__name__}: {exc}")
            continue
        latency[k] = time.perf_counter() - start
        clean[k] = kind is None
        if kind is None:
            unexpected_safe += int(command.safe)
            continue
        injected[kind] += 1
        got = (command.reason or "").split(":", 1)[0]
        if not command.safe or got != REASONS[kind]:
            wrong.append(f"step {k} ({kind}): {command.reason!r}")
    memory["end"] = {"rss_bytes": rss_bytes(), "traced_bytes": tracemalloc.get_traced_memory()[0]}
    tracemalloc.stop()

    def percentiles(values: np.ndarray) -> dict[str, float]:
        ms = 1e3 * values
        return {"p50_ms": float(np.median(ms)), "p99_ms": float(np.percentile(ms, 99)),
                "max_ms": float(ms.max())}

    return {"steps": steps, "fault_rate": fault_rate, "seed": seed, "rate_hz": rate_hz,
            "faults_injected": dict(injected), "faults_counted": dict(ctl.faults),
            "wrong_or_missing_reason": wrong[:20], "wrong_count": len(wrong),
            "exceptions_escaped": escaped[:20], "escaped_count": len(escaped),
            "clean_steps": int(clean.sum()), "clean_steps_given_safe": unexpected_safe,
            "memory": memory,
            "rss_growth_bytes": memory["end"]["rss_bytes"] - memory["start"]["rss_bytes"],
            "traced_growth_bytes": (memory["end"]["traced_bytes"]
                                    - memory["start"]["traced_bytes"]),
            "latency_all": percentiles(latency[latency > 0]),
            "latency_clean": percentiles(latency[clean])}


def main() -> None:
    p = common.parser(__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=100_000)
    p.add_argument("--onnx", type=Path, default=None)
    p.add_argument("--fault-rate", type=float, default=0.1)
    p.add_argument("--seed", type=int, default=0)
    args = p.parse_args()
    steps = 5_000 if args.quick else args.steps
    if steps <= WARM_UP:
        p.error(f"--steps must exceed the warm-up of {WARM_UP}")
    scratch = Path(tempfile.mkdtemp(prefix="neural_rmp_soak_"))
    try:
        onnx = args.onnx or cpu_head(scratch)
        shown = Counter()
        with warnings.catch_warnings():
            # the controller's own warning policy (one per 25 faults) under Python's default
            # filters, counted here instead of printed
            warnings.resetwarnings()
            warnings.simplefilter("default")
            warnings.showwarning = lambda message, category, *rest: shown.update(
                [category.__name__])
            started = time.perf_counter()
            result = soak(onnx, steps, args.fault_rate, args.seed)
            result["wall_s"] = time.perf_counter() - started
        result["warnings_shown"] = dict(shown)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    result["onnx"] = "the cpu rmp head (tiny data)" if args.onnx is None else str(args.onnx)
    mem = result["memory"]
    print(f"soak of runtime.Controller: {steps:,} steps at 25 Hz (simulated clock), "
          f"{result['wall_s']:.0f} s, {common.cpu_model()}")
    rows = [[kind, result["faults_injected"].get(kind, 0), REASONS[kind]] for kind in KINDS]
    common.print_table(["fault", "injected", "reason given"], rows)
    print(f"faults counted by the controller: {result['faults_counted']}")
    print(f"wrong or missing reasons: {result['wrong_count']}; exceptions escaped: "
          f"{result['escaped_count']}; clean steps given the safe command: "
          f"{result['clean_steps_given_safe']} of {result['clean_steps']:,}")
    print(f"RSS {mem['start']['rss_bytes'] / 2**20:.1f} -> {mem['end']['rss_bytes'] / 2**20:.1f} "
          f"MiB; traced {mem['start']['traced_bytes'] / 2**10:.0f} -> "
          f"{mem['end']['traced_bytes'] / 2**10:.0f} KiB (from step {WARM_UP:,} to the end)")
    for name in ("latency_all", "latency_clean"):
        lat = result[name]
        print(f"{name.replace('_', ' ')}: p50 {lat['p50_ms']:.2f} ms, p99 {lat['p99_ms']:.2f} "
              f"ms, max {lat['max_ms']:.2f} ms")
    common.write_json(args.json, {"command": common.command_line(), "env": common.environment(),
                                  **result})
    if result["escaped_count"] or result["wrong_count"]:
        sys.exit(1)


if __name__ == "__main__":
    main()

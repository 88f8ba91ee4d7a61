"""The training precision (``model.module.precision``): ``fp32``, ``bf16`` (Lightning's
``bf16-mixed``: bf16 autocast of the forward pass, fp32 weights and optimiser) or ``auto``: a
start-up probe times training steps of a copy of the run's network on a batch of the run's
shapes in both, alternating, and picks the faster (which one is faster depends on the CPU:
benchmarks/train_precision.py measured bf16 at 1.7x fp32's speed on one host and 0.7x on
another).

``fp32`` keeps the trainer's own ``trainer.precision`` (``32-true`` on the CPU, ``16-mixed`` of
``trainer=gpu``), as does ``auto`` on an accelerator.
"""

from __future__ import annotations

import copy
import statistics
import time
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass, field

import torch

from neural_rmp.camera_views import camera_image_shape
from neural_rmp.config import ConfigError
from neural_rmp.models.network import NavigationNet

PRECISIONS = ("fp32", "bf16", "auto")
LIGHTNING_PRECISION = {"fp32": "32-true", "bf16": "bf16-mixed"}


@dataclass(frozen=True)
class PrecisionChoice:
    """The precision a run trains in; ``step_ms``: the probe's median ms per step (auto)."""

    asked: str
    chosen: str
    step_ms: dict[str, float] = field(default_factory=dict)

    @property
    def lightning(self) -> str:
        return LIGHTNING_PRECISION[self.chosen]

    def describe(self) -> str:
        if not self.step_ms:
            return f"precision {self.chosen}"
        timings = ", ".join(f"{k} {v:.1f} ms" for k, v in self.step_ms.items())
        return f"precision auto -> {self.chosen} (probe, per training step: {timings})"


def probe_batch(image_shape: tuple[int, int, int], batch_size: int,
                seed: int = 0) -> dict[str, torch.Tensor]:
    """A random batch of the run's shapes: images (B, 3, H, W) uint8 and every odometry input."""
    g = torch.Generator().manual_seed(seed)
    h, w, _ = image_shape
    b = int(batch_size)
    return {"image": torch.randint(0, 255, (b, 3, h, w), dtype=torch.uint8, generator=g),
            "waypoint": torch.randn(b, 2, generator=g),
            "local_velocity": torch.randn(b, 2, generator=g),
            "yaw_rate": torch.randn(b, generator=g), "steering": torch.randn(b, generator=g)}


def step_timer(net: NavigationNet, batch: dict[str, torch.Tensor], channels_last: bool,
               cast: Callable[[], AbstractContextManager]) -> Callable[[int], float]:
    """``time(n)``: seconds for n Adam steps of an L2 loss on a copy of ``net``."""
    model = copy.deepcopy(net).train()
    if channels_last:
        model = model.to(memory_format=torch.channels_last)
        batch = {**batch, "image": batch["image"].contiguous(memory_format=torch.channels_last)}
    optimiser = torch.optim.Adam(model.parameters(), 3e-4)

    def step() -> None:
        with cast():
            out = model(batch)
        loss = out.float().square().sum() / len(out)
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()

    def timed(n: int) -> float:
        start = time.perf_counter()
        for _ in range(n):
            step()
        return time.perf_counter() - start

    return timed


def probe(net: NavigationNet, batch: dict[str, torch.Tensor], channels_last: bool,
          rounds: int = 5, steps: int = 3) -> dict[str, float]:
    """Median ms per training step in fp32 and under bf16 autocast, measured alternately
    (after one warm-up round each) so that drift of the machine's speed hits both alike."""
    casts = {"fp32": nullcontext,
             "bf16": lambda: torch.autocast("cpu", dtype=torch.bfloat16)}
    timers = {mode: step_timer(net, batch, channels_last, cast) for mode, cast in casts.items()}
    for timer in timers.values():
        timer(2)
    times: dict[str, list[float]] = {mode: [] for mode in timers}
    for _ in range(rounds):
        for mode, timer in timers.items():
            times[mode].append(1e3 * timer(steps) / steps)
    return {mode: statistics.median(values) for mode, values in times.items()}


def choose_precision(cfg, net: NavigationNet) -> PrecisionChoice | None:
    """The precision ``cfg.model.module.precision`` asks for, or None to keep the trainer's
    own ``trainer.precision`` (``fp32``, the default, and ``auto`` on an accelerator)."""
    asked = str(cfg.model.module.get("precision", "fp32"))
    if asked not in PRECISIONS:
        raise ConfigError(f"config key model.module.precision must be one of "
                          f"{', '.join(PRECISIONS)}; got {asked!r}")
    if asked == "fp32":
        return None
    if asked == "bf16":
        return PrecisionChoice(asked, asked)
    if str(cfg.trainer.get("accelerator", "cpu")) != "cpu":
        return None
    batch = probe_batch(camera_image_shape(cfg.data.camera),
                        int(cfg.data.loader.batch_size))
    timings = probe(net, batch, bool(cfg.model.module.get("channels_last", False)))
    return PrecisionChoice(asked, min(timings, key=timings.get), timings)

"""The real-time controller for the car: an exported network plus the expert's solve.

    from neural_rmp.runtime.controller import Controller
    ctl = Controller.from_file("rmp.onnx")             # or a TensorRT .engine on the Jetson
    speed_cmd, steering_cmd = ctl.step(image, speed, steering, yaw_rate, waypoint)

``step`` takes the camera image (H, W, 3) uint8 RGB, the car's speed m/s, steering angle ψ rad,
yaw rate rad/s and the waypoint (x, y) m in the robot frame (x forward, y left), runs the
network, turns its prediction into [v̇, ψ̇] with the expert of the training config (rmp: the
pull-back solve; depth: the expert on the predicted scan; controls: direct), and integrates
them over one control period into the speed and steering commands the car's low-level
controller tracks. Timing statistics (network, solve, whole step) are kept; a step slower than
the period warns (once per ``warn_every`` misses).
"""

from __future__ import annotations

import json
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from neural_rmp.agents.heads import controls_from_prediction
from neural_rmp.rmp.expert import Expert
from neural_rmp.runtime.model_file import ExportError, read_metadata
from neural_rmp.runtime.predictors import OnnxPredictor, TensorRTPredictor


@dataclass
class Timing:
    """Seconds per step of each stage (most recent ``window`` steps)."""

    window: int = 1000
    samples: dict[str, list[float]] = field(default_factory=dict)
    missed: int = 0
    steps: int = 0

    def add(self, name: str, seconds: float) -> None:
        values = self.samples.setdefault(name, [])
        values.append(seconds)
        if len(values) > self.window:
            del values[0]

    def summary(self) -> dict[str, dict[str, float]]:
        """Mean, median, 99th percentile and max in ms, per stage."""
        out = {}
        for name, values in self.samples.items():
            v = np.asarray(values) * 1e3
            out[name] = {"mean_ms": float(v.mean()), "p50_ms": float(np.median(v)),
                         "p99_ms": float(np.percentile(v, 99)), "max_ms": float(v.max())}
        return out


class Controller:
    """Network + solve at a fixed control rate (``rate_hz``, the paper: 25 Hz)."""

    def __init__(self, predictor, meta: dict[str, str], rate_hz: float = 25.0,
                 warn_every: int = 25) -> None:
        self.predict = predictor
        self.head = meta["head"]
        self.inputs = json.loads(meta["inputs"])
        cfg = OmegaConf.create(meta["config"])
        self.expert = Expert.from_config(cfg)
        self.vehicle = self.expert.vehicle
        angles = np.asarray(json.loads(meta["laser_angles"]))
        self.laser = (np.cos(angles), np.sin(angles),
                      np.asarray(self.vehicle.laser_mount, dtype=float))
        self.camera = json.loads(meta["camera"])
        self.period = 1.0 / float(rate_hz)
        self.warn_every = int(warn_every)
        self.timing = Timing()

    @classmethod
    def from_file(cls, path: str | Path, rate_hz: float = 25.0, threads: int = 1,
                  onnx_for_metadata: str | Path | None = None) -> Controller:
        """From an ONNX file, or a TensorRT ``.engine`` (its metadata from the ONNX file it was
        built from: ``onnx_for_metadata``, default the same name with ``.onnx``)."""
        path = Path(path)
        if path.suffix == ".engine":
            source = Path(onnx_for_metadata) if onnx_for_metadata else path.with_suffix(".onnx")
            if not path.is_file():
                raise ExportError(f"{path}: TensorRT engine does not exist")
            return cls(TensorRTPredictor(path), read_metadata(source), rate_hz)
        return cls(OnnxPredictor(path, threads), read_metadata(path), rate_hz)

    def predict_batch(self, images: np.ndarray, speed, steering, yaw_rate, waypoint
                      ) -> np.ndarray:
        """Predictions (B, ...) in label units for B cars (images (B, H, W, 3) uint8)."""
        speed = np.atleast_1d(np.asarray(speed, float))
        batch = {"image": np.asarray(images), "waypoint": np.asarray(waypoint, float
                                                                      ).reshape(-1, 2),
                 "local_velocity": np.stack((speed, np.zeros_like(speed)), -1),
                 "yaw_rate": np.atleast_1d(np.asarray(yaw_rate, float)),
                 "steering": np.atleast_1d(np.asarray(steering, float))}
        out = np.asarray(self.predict(batch), dtype=np.float64)
        if not np.all(np.isfinite(out)):
            raise FloatingPointError("the network predicted NaN or infinite values")
        return out

    def controls(self, predicted: np.ndarray, speed, steering, yaw_rate, waypoint
                 ) -> np.ndarray:
        """[v̇ m/s², ψ̇ rad/s] (B, 2) from predictions (B, ...)."""
        speed = np.atleast_1d(np.asarray(speed, float))
        velocity = np.stack((speed, np.zeros_like(speed)), -1)
        return controls_from_prediction(self.head, self.expert, predicted,
                                        np.atleast_1d(np.asarray(steering, float)),
                                        np.atleast_1d(np.asarray(yaw_rate, float)), velocity,
                                        np.asarray(waypoint, float).reshape(-1, 2), self.laser)

    def step(self, image: np.ndarray, speed: float, steering: float, yaw_rate: float,
             waypoint) -> tuple[float, float]:
        """(speed command m/s, steering command rad) for the next control period."""
        start = time.perf_counter()
        predicted = self.predict_batch(np.asarray(image)[None], speed, steering, yaw_rate,
                                       waypoint)
        mid = time.perf_counter()
        accel, steer_rate = self.controls(predicted, speed, steering, yaw_rate, waypoint)[0]
        v = self.vehicle
        steer_rate = float(np.clip(steer_rate, -v.steering_rate_limit, v.steering_rate_limit))
        speed_cmd = float(speed) + float(accel) * self.period
        if v.speed_cap is not None:
            speed_cmd = float(np.clip(speed_cmd, -v.speed_cap, v.speed_cap))
        steering_cmd = float(np.clip(float(steering) + steer_rate * self.period,
                                     -v.steering_limit, v.steering_limit))
        end = time.perf_counter()
        t = self.timing
        t.add("network", mid - start)
        t.add("solve", end - mid)
        t.add("step", end - start)
        t.steps += 1
        if end - start > self.period:
            t.missed += 1
            if t.missed % self.warn_every == 1:
                warnings.warn(f"control step took {1e3 * (end - start):.1f} ms, over the "
                              f"{1e3 * self.period:.1f} ms period ({t.missed} of {t.steps} "
                              "steps missed)", RuntimeWarning, stacklevel=2)
        return speed_cmd, steering_cmd

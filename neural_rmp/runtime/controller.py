"""The real-time controller for the car: an exported network plus the expert's solve.

    from neural_rmp.runtime.controller import Controller
    ctl = Controller.from_file("rmp.onnx")             # or a TensorRT .engine on the Jetson
    command = ctl.step(image, speed, steering, yaw_rate, waypoint, image_time=stamp)
    speed_cmd, steering_cmd = command             # command.reason: None, or why it braked

``step`` takes the camera image (H, W, 3) uint8 RGB, the car's speed m/s, steering angle ψ rad,
yaw rate rad/s and the waypoint (x, y) m in the robot frame (x forward, y left), runs the
network, turns its prediction into [v̇, ψ̇] with the expert of the training config (rmp: the
pull-back solve; depth: the expert on the predicted scan; controls: direct), and integrates
them over one control period into the speed and steering commands the car's low-level
controller tracks. Timing statistics (network, solve, whole step) are kept.

With ``obstacle_rmps`` w (an rmp head) ``step`` also takes ``obstacles``, the car's laser
returns as points (M, 2) m in the robot frame (a row that is not finite: no return), and their
obstacle RMPs, the expert's scaled by w, are combined with the predicted ones before the solve
(as ``evaluate.py learned_obstacle_rmps``); without them the step is not trusted.

The controller fails safe: a missing, malformed or NaN input, an out-of-range speed, steering,
yaw rate or waypoint, obstacle points that are not (M, 2), a camera frame older than
``Guard.max_frame_age``, a network output or command that is not finite, any exception of the
network or the solve, or a step over ``Guard.deadline`` gives the safe command instead (brake
toward rest at ``Guard.brake_decel``, hold the steering) with the reason in ``Command.reason``;
``step`` itself never raises.
``faults`` counts the reasons by kind; one warning per ``warn_every`` faults is logged to the
``neural_rmp.runtime.controller`` logger.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import time
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from neural_rmp import heads
from neural_rmp.agents.failsafe import BRAKE_DECEL, brake_controls
from neural_rmp.camera_views import camera_image_shape
from neural_rmp.compiled import HAVE_NUMBA
from neural_rmp.config import human
from neural_rmp.limits import load_yaml
from neural_rmp.rmp.expert import Expert
from neural_rmp.runtime.model_file import ExportError, read_metadata
from neural_rmp.runtime.predictors import OnnxPredictor, TensorRTPredictor

MAX_OBSTACLE_POINTS = 4096  # laser returns a step may hand in
LOG = logging.getLogger(__name__)  # the fault reports (a long-running loop: no warnings
                                   # registry that grows with every distinct message)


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


@dataclass(frozen=True)
class Guard:
    """When the controller stops trusting a step (seconds, metres, radians)."""

    max_frame_age: float = 0.2          # s between the image's capture and the step
    deadline: float | None = None       # s a step may take (None: the control period)
    brake_decel: float = BRAKE_DECEL    # m/s² of the safe command
    max_speed: float = 5.0              # |speed| m/s accepted as a measurement
    max_yaw_rate: float = 10.0          # |yaw rate| rad/s accepted
    steering_margin: float = 0.05       # rad a measured |ψ| may exceed the steering limit
    max_waypoint_distance: float = 50.0  # m

    def __post_init__(self) -> None:
        for name in ("max_frame_age", "brake_decel", "max_speed", "max_yaw_rate",
                     "max_waypoint_distance"):
            value = getattr(self, name)
            if not np.isfinite(value) or value <= 0:
                raise ValueError(f"Guard.{name} must be a finite number > 0, got {value!r}")
        if not np.isfinite(self.steering_margin) or self.steering_margin < 0:
            raise ValueError(f"Guard.steering_margin must be >= 0, got {self.steering_margin!r}")
        if self.deadline is not None and not (np.isfinite(self.deadline) and self.deadline > 0):
            raise ValueError(f"Guard.deadline must be None or > 0, got {self.deadline!r}")


@dataclass(frozen=True)
class Command:
    """What the car's low-level controller tracks next period; unpacks as (speed, steering)."""

    speed: float                 # m/s, signed (x forward)
    steering: float              # rad
    reason: str | None = None    # why the safe command replaced the network's (None: it did not)

    def __iter__(self) -> Iterator[float]:
        yield self.speed
        yield self.steering

    @property
    def safe(self) -> bool:
        """Whether this is the safe command (brake, steering held)."""
        return self.reason is not None


class Controller:
    """Network + solve at a fixed control rate (``rate_hz``, the paper: 25 Hz), failing safe."""

    def __init__(self, predictor, meta: dict[str, str], rate_hz: float = 25.0,
                 warn_every: int = 25, guard: Guard | None = None,
                 clock: Callable[[], float] = time.monotonic,
                 origin: str = "the exported file's config",
                 obstacle_rmps: float | None = None) -> None:
        """``clock``: the time base of ``step``'s ``image_time`` (s); ``origin``: what config
        errors name; ``obstacle_rmps`` w > 0: the laser returns' obstacle RMPs combined with
        the prediction at weight w (None: the prediction alone)."""
        self.predict = predictor
        self.inputs = json.loads(meta["inputs"])
        cfg = load_yaml(meta["config"], origin)
        self.expert = Expert.from_config(cfg, origin=origin)
        if not HAVE_NUMBA and self.expert.params.backend != "numpy":
            # without numba the expert's array form is the fast one
            self.expert = Expert(self.expert.vehicle,
                                 dataclasses.replace(self.expert.params, backend="numpy"))
        self.spec = heads.from_file(meta["head"], cfg)
        self.head = self.spec.name
        self.obstacle_rmps = heads.check_obstacle_weight(self.spec, obstacle_rmps)
        self.vehicle = self.expert.vehicle
        angles = np.asarray(json.loads(meta["laser_angles"]))
        self.laser = (np.cos(angles), np.sin(angles),
                      np.asarray(self.vehicle.laser_mount, dtype=float))
        self.camera = json.loads(meta["camera"])
        if not (np.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"rate_hz must be a finite number > 0, got {rate_hz!r}")
        self.period = 1.0 / float(rate_hz)
        self.guard = guard or Guard()
        self.deadline = self.guard.deadline or self.period
        self.clock = clock
        self.warn_every = int(warn_every)
        self.timing = Timing()
        self.faults: Counter[str] = Counter()
        self.last_steering = 0.0  # rad, the last steering command

    @classmethod
    def from_file(cls, path: str | Path, rate_hz: float = 25.0, threads: int = 1,
                  onnx_for_metadata: str | Path | None = None,
                  guard: Guard | None = None, obstacle_rmps: float | None = None
                  ) -> Controller:
        """From an ONNX file, or a TensorRT ``.engine`` (its metadata from the ONNX file it was
        built from: ``onnx_for_metadata``, default the same name with ``.onnx``)."""
        path = Path(path)
        if path.suffix == ".engine":
            source = Path(onnx_for_metadata) if onnx_for_metadata else path.with_suffix(".onnx")
            if not path.is_file():
                raise ExportError(f"{path}: TensorRT engine does not exist")
            return cls(TensorRTPredictor(path), read_metadata(source), rate_hz, guard=guard,
                       origin=f"the config stored in {source}", obstacle_rmps=obstacle_rmps)
        return cls(OnnxPredictor(path, threads), read_metadata(path), rate_hz, guard=guard,
                   origin=f"the config stored in {path}", obstacle_rmps=obstacle_rmps)

    def predict_batch(self, images: np.ndarray, speed, steering, yaw_rate, waypoint
                      ) -> np.ndarray:
        """Predictions (B, ...) in label units for B cars (images (B, H, W, 3) uint8);
        FloatingPointError when one is NaN or infinite."""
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

    def controls(self, predicted: np.ndarray, speed, steering, yaw_rate, waypoint,
                 obstacles: np.ndarray | None = None) -> np.ndarray:
        """[v̇ m/s², ψ̇ rad/s] (B, 2) from predictions (B, ...); with ``obstacle_rmps``, the
        laser returns ``obstacles`` (B, M, 2) m robot frame (rows not finite are ignored)."""
        speed = np.atleast_1d(np.asarray(speed, float))
        velocity = np.stack((speed, np.zeros_like(speed)), -1)
        points, mask, weight = None, None, 0.0
        if self.obstacle_rmps is not None and obstacles is not None:
            points = np.asarray(obstacles, float).reshape(len(speed), -1, 2)
            mask = np.all(np.isfinite(points), axis=-1)
            points = np.where(mask[..., None], points, 0.0)
            weight = self.obstacle_rmps
        return heads.solve(self.spec, self.expert, predicted,
                           np.atleast_1d(np.asarray(steering, float)),
                           np.atleast_1d(np.asarray(yaw_rate, float)), velocity,
                           np.asarray(waypoint, float).reshape(-1, 2), self.laser,
                           obstacles=points, obstacle_mask=mask, obstacle_weight=weight)

    def check_inputs(self, image, speed, steering, yaw_rate, waypoint,
                     image_time: float | None, now: float, obstacles=None) -> str | None:
        """Why these inputs cannot be trusted (one line), or None."""
        g = self.guard
        if self.obstacle_rmps is not None:
            why = _obstacle_problem(obstacles)
            if why is not None:
                return why
        shape = camera_image_shape(self.camera)
        if image is None:
            return "input: no camera image"
        image = np.asarray(image)
        if image.shape != shape or image.dtype != np.uint8:
            return (f"input: camera image is {image.dtype}{list(image.shape)}, expected "
                    f"uint8{list(shape)}")
        values = {"speed": speed, "steering": steering, "yaw_rate": yaw_rate}
        for name, value in values.items():
            if not _is_finite_scalar(value):
                return f"input: {name} is {value!r}, not a finite number"
        w = np.asarray(waypoint, dtype=float) if _numeric(waypoint) else None
        if w is None or w.shape != (2,) or not np.all(np.isfinite(w)):
            return f"input: waypoint is {waypoint!r}, not two finite numbers (m)"
        limit = self.vehicle.steering_limit + g.steering_margin
        if abs(float(speed)) > g.max_speed:
            return f"input: |speed| {human(float(speed))} m/s > {human(g.max_speed)} m/s"
        if abs(float(steering)) > limit:
            return f"input: |steering| {human(float(steering))} rad > {human(limit)} rad"
        if abs(float(yaw_rate)) > g.max_yaw_rate:
            return (f"input: |yaw rate| {human(float(yaw_rate))} rad/s > "
                    f"{human(g.max_yaw_rate)} rad/s")
        if float(np.hypot(*w)) > g.max_waypoint_distance:
            return (f"input: waypoint {human(float(np.hypot(*w)))} m away > "
                    f"{human(g.max_waypoint_distance)} m")
        if image_time is not None:
            if not _is_finite_scalar(image_time):
                return f"input: image_time is {image_time!r}, not a finite number"
            age = now - float(image_time)
            if age > g.max_frame_age:
                return (f"stale frame: the image is {1e3 * age:.0f} ms old > "
                        f"{1e3 * g.max_frame_age:.0f} ms")
        return None

    def safe_command(self, speed, steering) -> tuple[float, float]:
        """Brake toward rest at the guard's deceleration; hold the steering (the measured
        angle when it is finite and within the limit, else the last command)."""
        v = float(speed) if _is_finite_scalar(speed) else float("nan")
        if np.isfinite(v) and abs(v) <= self.guard.max_speed:
            accel = brake_controls(np.array([v]), self.period, self.guard.brake_decel)[0, 0]
            speed_cmd = v + float(accel) * self.period
        else:
            speed_cmd = 0.0
        limit = self.vehicle.steering_limit
        hold = (float(steering) if _is_finite_scalar(steering)
                and abs(float(steering)) <= limit + self.guard.steering_margin
                else self.last_steering)
        return speed_cmd, float(np.clip(hold, -limit, limit))

    def step(self, image: np.ndarray | None, speed: float, steering: float, yaw_rate: float,
             waypoint, image_time: float | None = None, obstacles=None) -> Command:
        """The command for the next control period. ``image_time``: when the image was
        captured, on this controller's ``clock`` (s; None: not checked); ``obstacles``: the
        laser returns (M, 2) m robot frame, needed with ``obstacle_rmps``."""
        start = time.perf_counter()
        reason = self.check_inputs(image, speed, steering, yaw_rate, waypoint, image_time,
                                   self.clock(), obstacles)
        mid = start
        command = None
        if reason is None:
            try:
                predicted = self.predict_batch(np.asarray(image)[None], speed, steering,
                                               yaw_rate, waypoint)
                mid = time.perf_counter()
                with np.errstate(all="ignore"):
                    accel, steer_rate = self.controls(
                        predicted, speed, steering, yaw_rate, waypoint,
                        None if obstacles is None else np.asarray(obstacles, float)[None])[0]
                if not (np.isfinite(accel) and np.isfinite(steer_rate)):
                    raise FloatingPointError("the solve gave a NaN or infinite command")
                command = self._integrate(float(accel), float(steer_rate), speed, steering)
            except FloatingPointError as exc:
                reason = f"not finite: {exc}"
            except Exception as exc:  # the control loop never raises
                reason = f"error: {type(exc).__name__}: {exc}"
        end = time.perf_counter()
        if reason is None and end - start > self.deadline:
            reason = (f"deadline: the step took {1e3 * (end - start):.1f} ms > "
                      f"{1e3 * self.deadline:.1f} ms")
        if reason is not None:
            command = self.safe_command(speed, steering)
            self._fault(reason)
        t = self.timing
        t.add("step", end - start)
        if mid > start:
            t.add("network", mid - start)
            t.add("solve", end - mid)
        t.steps += 1
        if end - start > self.period:
            t.missed += 1
        self.last_steering = command[1]
        return Command(command[0], command[1], reason)

    def _integrate(self, accel: float, steer_rate: float, speed, steering) -> tuple[float, float]:
        """[v̇, ψ̇] over one period → (speed, steering) commands within the vehicle's limits."""
        v = self.vehicle
        steer_rate = float(np.clip(steer_rate, -v.steering_rate_limit, v.steering_rate_limit))
        speed_cmd = float(speed) + accel * self.period
        if v.speed_cap is not None:
            speed_cmd = float(np.clip(speed_cmd, -v.speed_cap, v.speed_cap))
        steering_cmd = float(np.clip(float(steering) + steer_rate * self.period,
                                     -v.steering_limit, v.steering_limit))
        return speed_cmd, steering_cmd

    def _fault(self, reason: str) -> None:
        kind = reason.split(":", 1)[0]
        self.faults[kind] += 1
        total = sum(self.faults.values())
        if total % self.warn_every == 1 or self.warn_every == 1:
            LOG.warning("safe command (brake, steering held): %s (%d of %d steps)", reason,
                        total, self.timing.steps + 1)


def _obstacle_problem(obstacles) -> str | None:
    """Why ``obstacles`` are not laser returns (M, 2) m (at most MAX_OBSTACLE_POINTS), or None."""
    if obstacles is None:
        return "input: no obstacle points (the controller combines their obstacle RMPs)"
    if not _numeric(obstacles):
        return "input: obstacle points are not numbers"
    shape = np.shape(obstacles)
    if len(shape) != 2 or shape[1] != 2 or shape[0] > MAX_OBSTACLE_POINTS:
        return (f"input: obstacle points have shape {list(shape)}, expected (M, 2) m with "
                f"M <= {MAX_OBSTACLE_POINTS}")
    return None


def _numeric(value) -> bool:
    try:
        np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return False
    return True


def _is_finite_scalar(value) -> bool:
    if isinstance(value, bool) or not _numeric(value):
        return False
    a = np.asarray(value, dtype=float)
    return a.shape == () and bool(np.isfinite(a))

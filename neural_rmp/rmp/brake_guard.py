"""The brake guard: a forward speed the free distance ahead can still shed (robot frame, m).

The obstacle RMPs alone do not stop a car at 0.9 m/s before a flat wall the map does not show
(a closed door); the guard caps the commanded forward acceleration so that braking at a given
deceleration stops the car short of the nearest obstacle point in the strip straight ahead, or
in the band the car sweeps along the circle its steering drives.
"""

from __future__ import annotations

import math

import numpy as np

from neural_rmp.compiled import HAVE_NUMBA, njit


def nearest_in_strip(obstacles: np.ndarray, valid: np.ndarray | None, half_width: float,
                     behind: bool = False) -> np.ndarray:
    """(B,) m: the distance along x to the nearest obstacle point (B, M, 2), robot frame, in
    the strip |y| ≤ ``half_width`` ahead of the rear axle (x > 0; ``behind``: x < 0); inf when
    there is none. ``valid`` (B, M) marks real points (None: all)."""
    pts = np.asarray(obstacles, dtype=np.float64)
    if not HAVE_NUMBA:  # the car's install: the same search in numpy
        along = -pts[..., 0] if behind else pts[..., 0]
        inside = (along > 0.0) & (np.abs(pts[..., 1]) <= half_width)
        if valid is not None:
            inside &= np.asarray(valid, dtype=bool)
        return np.where(inside, along, np.inf).min(axis=-1, initial=np.inf)
    batch = pts.shape[:-2]
    cars = math.prod(batch)
    flat = np.ascontiguousarray(pts.reshape(cars, pts.shape[-2], 2))
    mask = (np.ones((1, 1), np.bool_) if valid is None else
            np.ascontiguousarray(np.broadcast_to(valid, pts.shape[:-1]).reshape(flat.shape[:2]),
                                 dtype=np.bool_))
    out = _nearest_in_strip(flat, mask, valid is not None, float(half_width),
                            -1.0 if behind else 1.0)
    return out.reshape(batch)


@njit(cache=True, nogil=True)
def _nearest_in_strip(pts, mask, has_mask, half_width, sign):  # pragma: no cover - compiled
    """The loop of :func:`nearest_in_strip` over cars (B,) and points (M,)."""
    out = np.full(pts.shape[0], np.inf)
    for b in range(pts.shape[0]):
        for k in range(pts.shape[1]):
            along = sign * pts[b, k, 0]
            if (along > 0.0 and abs(pts[b, k, 1]) <= half_width and along < out[b]
                    and (not has_mask or mask[b, k])):
                out[b] = along
    return out


def free_on_arc(obstacles: np.ndarray, valid: np.ndarray | None, curvature: np.ndarray,
                half_width: float, front: float) -> np.ndarray:
    """(B,) m: how far the rear axle drives along the circle of signed ``curvature`` (B,) 1/m
    (left positive) before the car's front part (robot frame x ∈ [0, ``front``],
    |y| ≤ ``half_width``) reaches the nearest obstacle point (B, M, 2), robot frame, within
    half a turn; inf when none is reached. Nearly straight cars (|κ| < 1e-3) use the strip
    ahead (:func:`nearest_in_strip` less ``front``)."""
    pts = np.asarray(obstacles, dtype=float)
    kappa = np.asarray(curvature, dtype=float)
    straight = nearest_in_strip(pts, valid, half_width) - front
    bent = np.abs(kappa) >= 1e-3
    if not bent.any():
        return straight
    radius = 1.0 / np.where(bent, kappa, 1.0)[:, None]  # signed: centre at (0, radius)
    r = np.abs(radius)
    rho = np.hypot(pts[..., 0], pts[..., 1] - radius)  # the point's distance from the centre
    inside = (rho >= r - half_width) & (rho <= np.hypot(r + half_width, front))
    # the angle the car turns about the centre until its rear axle is level with the point,
    # less the angle by which the front part's furthest reach at that radius leads the axle
    level = np.mod(np.arctan2(pts[..., 0], np.sign(radius) * (radius - pts[..., 1])), 2 * np.pi)
    reach = np.minimum(front, np.sqrt(np.maximum(rho**2 - (r - half_width) ** 2, 0.0)))
    lead = np.arcsin(np.clip(reach / np.maximum(rho, 1e-9), 0.0, 1.0))
    inside &= level <= np.pi
    if valid is not None:
        inside &= np.asarray(valid, dtype=bool)
    along = np.where(inside, r * np.maximum(level - lead, 0.0), np.inf).min(axis=-1)
    return np.where(bent, along, straight)


def brake_guard_controls(controls: np.ndarray, speed: np.ndarray, obstacles: np.ndarray,
                         valid: np.ndarray | None, front: float, half_width: float,
                         decel: float, dt: float, margin: float = 0.05,
                         curvature: np.ndarray | None = None) -> np.ndarray:
    """Controls (B, 2) [v̇ m/s², ψ̇ rad/s] with v̇ lowered so that a car moving forwards can
    stop at ``decel`` m/s² before the nearest obstacle point (B, M, 2), robot frame, in the
    strip ahead (|y| ≤ ``half_width`` + ``margin``, x > 0) — or, given the cars' ``curvature``
    (B,) 1/m, in the band they sweep along that circle (:func:`free_on_arc`): its speed after
    this step is at most √(2 · decel · (free distance − ``margin``)), the free distance counted
    from the car's ``front`` (m); a copy. ``valid`` (B, M) marks real points (None: all)."""
    out = np.array(controls, dtype=float, copy=True)
    if curvature is None:
        free = nearest_in_strip(obstacles, valid, half_width + margin) - front
    else:
        free = free_on_arc(obstacles, valid, curvature, half_width + margin, front)
    free = np.maximum(free - margin, 0.0)
    allowed = np.sqrt(2.0 * decel * free)
    speed = np.asarray(speed, dtype=float)
    cap = (allowed - speed) / dt
    forward = speed >= 0.0
    out[..., 0] = np.where(forward & np.isfinite(cap), np.minimum(out[..., 0], cap), out[..., 0])
    return out

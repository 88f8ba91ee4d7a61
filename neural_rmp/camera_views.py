"""Camera views: which way each of the car's cameras looks, and the image they make together.

A camera config (``data.camera``) names its views (``front``, ``left``, ``rear``, ``right`` or
yaws in degrees, robot frame, counter-clockwise from x); the views are rendered from the same
mount and set side by side, in their order, in one image (H, W · views, 3) — what shards store,
the network splits, the export takes and the car's runtime expects. No simulator needed here.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

VIEW_YAWS = {"front": 0.0, "left": 90.0, "rear": 180.0, "right": -90.0}
"""Named camera views: yaw about the mount, degrees, robot frame (counter-clockwise from x)."""


def view_yaws(views: Iterable[Any]) -> tuple[float, ...]:
    """Yaws (deg) of camera ``views``: names of VIEW_YAWS or numbers (deg)."""
    out = []
    for view in views:
        if isinstance(view, str) and view in VIEW_YAWS:
            out.append(VIEW_YAWS[view])
            continue
        try:
            out.append(float(view))
        except (TypeError, ValueError):
            raise ValueError(f"camera view {view!r} must be one of {', '.join(VIEW_YAWS)} or a "
                             "yaw in degrees") from None
    if not out:
        raise ValueError("camera views must name at least one view")
    return tuple(out)


def camera_views(camera: Mapping[str, Any]) -> tuple[Any, ...]:
    """The views of a camera config node or dict (one without ``views`` has the front view)."""
    return tuple(camera.get("views", None) or ("front",))


def camera_image_shape(camera: Mapping[str, Any]) -> tuple[int, int, int]:
    """(H, W · views, 3): the image of a camera config node or dict (views side by side,
    in their order)."""
    return int(camera["height"]), int(camera["width"]) * len(camera_views(camera)), 3

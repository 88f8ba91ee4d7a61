"""Read and write ROS map_server maps (a YAML file next to a PGM or PNG image).

YAML keys (ROS 1 map_server / ROS 2 nav2_map_server): ``image`` (path, relative to the YAML),
``resolution`` (m/pixel), ``origin`` [x, y, yaw] (pose of the lower-left pixel, m, rad),
``negate`` (0/1), ``occupied_thresh``, ``free_thresh`` and optionally ``mode``
(``trinary`` default, ``scale`` or ``raw``). A pixel value v becomes p = (255 − v)/255
(``negate``: p = v/255); p > occupied_thresh is occupied, p < free_thresh free, otherwise unknown
(``scale`` mode's intermediate probabilities are kept as unknown: they are not safe to drive).
``raw`` mode reads 0 as free, 100 as occupied and anything else as unknown. Colour images are
averaged over their colour channels, alpha is ignored. The image's first row is the map's top
(largest y), so rows are flipped on the way in and out. A map is data from outside: its YAML
may not use aliases and its image may hold at most ``neural_rmp.limits.MAX_MAP_CELLS`` cells,
both checked before the image is decoded.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from neural_rmp.config import one_line
from neural_rmp.io import atomic_path
from neural_rmp.limits import (
    MAX_MAP_CELLS,
    InputTooLarge,
    UnsafeYAML,
    check_map_cells,
    load_yaml,
)
from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, UNKNOWN, Floorplan, FloorplanError

REQUIRED_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh")
MODES = ("trinary", "scale", "raw")
# What map_saver writes: occupied black, free near-white, unknown grey.
WRITE_VALUES = {OCCUPIED: 0, FREE: 254, UNKNOWN: 205}
WRITE_THRESHOLDS = {"occupied_thresh": 0.65, "free_thresh": 0.196}


def read_ros_map(yaml_path: str | Path, name: str | None = None) -> Floorplan:
    """Load a map_server map; every problem is one FloorplanError naming the file and key."""
    yaml_path = Path(yaml_path)
    if not yaml_path.is_file():
        raise FloorplanError(f"{yaml_path}: map YAML file does not exist")
    try:
        meta = load_yaml(yaml_path.read_bytes(), str(yaml_path))
    except UnsafeYAML as exc:
        raise FloorplanError(str(exc)) from None
    except yaml.YAMLError as exc:
        raise FloorplanError(f"{yaml_path}: not valid YAML ({one_line(exc)})") from None
    if not isinstance(meta, dict):
        raise FloorplanError(f"{yaml_path}: expected a mapping of map_server keys")
    missing = [key for key in REQUIRED_KEYS if key not in meta]
    if missing:
        raise FloorplanError(f"{yaml_path}: missing key(s) {', '.join(missing)} "
                             f"(map_server needs {', '.join(REQUIRED_KEYS)})")
    resolution = _number(meta, "resolution", yaml_path)
    origin = meta["origin"]
    if not isinstance(origin, list | tuple) or len(origin) != 3:
        raise FloorplanError(f"{yaml_path}: key origin must be [x, y, yaw], got {origin!r}")
    origin_values = tuple(_number({"origin": v}, "origin", yaml_path) for v in origin)
    negate = meta["negate"]
    if negate not in (0, 1, True, False):
        raise FloorplanError(f"{yaml_path}: key negate must be 0 or 1, got {negate!r}")
    occupied = _number(meta, "occupied_thresh", yaml_path)
    free = _number(meta, "free_thresh", yaml_path)
    if not 0.0 <= free <= occupied <= 1.0:
        raise FloorplanError(f"{yaml_path}: need 0 <= free_thresh <= occupied_thresh <= 1, got "
                             f"free_thresh={free}, occupied_thresh={occupied}")
    mode = meta.get("mode", "trinary")
    if mode not in MODES:
        raise FloorplanError(f"{yaml_path}: key mode must be one of {', '.join(MODES)}, "
                             f"got {mode!r}")
    image_path = Path(str(meta["image"]))
    if not image_path.is_absolute():
        image_path = yaml_path.parent / image_path
    if not image_path.is_file():
        raise FloorplanError(f"{yaml_path}: image {image_path} (key image) does not exist")
    try:
        width, height = image_header_size(image_path)
        check_map_cells(width, height, f"{yaml_path}: image {image_path}")
    except InputTooLarge as exc:
        raise FloorplanError(str(exc)) from None
    pixels = cv2.imread(str(image_path), cv2.IMREAD_UNCHANGED)
    if pixels is None:
        raise FloorplanError(f"{yaml_path}: image {image_path} could not be decoded")
    grid = _classify(_grey(pixels), bool(negate), occupied, free, mode)
    return Floorplan(grid[::-1].copy(), resolution, origin_values,
                     name=name or yaml_path.stem, source=str(yaml_path))


def image_header_size(path: Path) -> tuple[int, int]:
    """(width, height) of an image from its header alone (Pillow opens lazily; nothing is
    decoded); a file Pillow cannot identify is left to the decoder's own error."""
    from PIL import Image

    try:
        with Image.open(path) as image:
            return image.size
    except Image.DecompressionBombError as exc:  # Pillow's own header check, far over ours
        raise InputTooLarge(f"{path}: over the limit of {MAX_MAP_CELLS:,} cells of a map "
                            f"({exc})") from None
    except (OSError, ValueError, SyntaxError):
        return (1, 1)


def write_ros_map(floorplan: Floorplan, yaml_path: str | Path, image_format: str = "pgm") -> Path:
    """Write a trinary map_server map (image next to the YAML, both atomically); returns YAML path.

    The image is written first, then the YAML that names it, so an interrupted write never
    leaves a YAML pointing at a missing or partial image.
    """
    if image_format not in ("pgm", "png"):
        raise ValueError(f"image_format must be pgm or png, got {image_format!r}")
    yaml_path = Path(yaml_path)
    image_path = yaml_path.with_suffix(f".{image_format}")
    pixels = np.full(floorplan.shape, WRITE_VALUES[UNKNOWN], dtype=np.uint8)
    pixels[floorplan.grid == FREE] = WRITE_VALUES[FREE]
    pixels[floorplan.grid == OCCUPIED] = WRITE_VALUES[OCCUPIED]
    ok, encoded = cv2.imencode(f".{image_format}", pixels[::-1])
    if not ok:
        raise OSError(f"could not encode {image_path}")
    with atomic_path(image_path) as tmp:
        tmp.write_bytes(encoded.tobytes())
    meta = {"image": image_path.name, "resolution": floorplan.resolution,
            "origin": [float(v) for v in floorplan.origin], "negate": 0,
            "mode": "trinary", **WRITE_THRESHOLDS}
    with atomic_path(yaml_path) as tmp:
        tmp.write_text(yaml.safe_dump(meta, sort_keys=False))
    return yaml_path


def _number(meta: dict[str, Any], key: str, path: Path) -> float:
    value = meta[key]
    if isinstance(value, bool) or not isinstance(value, int | float) or not np.isfinite(value):
        raise FloorplanError(f"{path}: key {key} must be a finite number, got {value!r}")
    if key == "resolution" and value <= 0:
        raise FloorplanError(f"{path}: key resolution must be > 0, got {value!r}")
    return float(value)


def _grey(pixels: np.ndarray) -> np.ndarray:
    """Pixel values in [0, 255] as float, colour channels averaged, alpha dropped."""
    scale = 255.0 / np.iinfo(pixels.dtype).max if pixels.dtype.kind == "u" else 1.0
    values = pixels.astype(np.float64) * scale
    if values.ndim == 3:
        values = values[..., :3].mean(axis=-1) if values.shape[-1] >= 3 else values[..., 0]
    return values


def _classify(values: np.ndarray, negate: bool, occupied: float, free: float,
              mode: str) -> np.ndarray:
    if mode == "raw":
        grid = np.full(values.shape, UNKNOWN, dtype=np.int8)
        grid[values == 0] = FREE
        grid[values == 100] = OCCUPIED
        return grid
    p = values / 255.0 if negate else (255.0 - values) / 255.0
    grid = np.full(values.shape, UNKNOWN, dtype=np.int8)
    grid[p > occupied] = OCCUPIED
    grid[p < free] = FREE
    return grid

"""The registry of named spaces (``conf/spaces.yaml``), ROS maps as spaces, and their statistics.

    python -m neural_rmp.sim.spaces [--split all|train|holdout|novel|novel_tuning|
                                            slam|slam_train]
                                    [--atlas PATH] [--json PATH]

prints per space its free area, rooms, doors, narrowest passage and clutter, and writes a
top-down atlas PNG of all of them.
"""

from __future__ import annotations

import argparse
import hashlib
import inspect
import re
from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path

import numpy as np
from omegaconf import OmegaConf

from neural_rmp.config import config_dir
from neural_rmp.ranges import check_ranges
from neural_rmp.sim import slam as slam_module
from neural_rmp.sim.conditioning import MapConditioning, condition
from neural_rmp.sim.maps.drawn import read_drawing
from neural_rmp.sim.maps.floorplan import Floorplan, FloorplanError
from neural_rmp.sim.maps.generator import clearance_map, connected_at, generate, stable_seed
from neural_rmp.sim.maps.layout import Layout
from neural_rmp.sim.maps.rosmap import read_ros_map, write_ros_map
from neural_rmp.sim.slam import SlamStyle, draw_slam_map, map_frame

# novel: building types train and holdout never use; novel_tuning: more of them, for tuning
SPLITS = ("train", "holdout", "novel", "novel_tuning")
# the SLAM drawing code as imported: a process keys its cached maps by the code it runs, not by
# a slam.py edited on disk since
SLAM_CODE = hashlib.sha1(inspect.getsource(slam_module).encode()).hexdigest()


@dataclass(frozen=True)
class Space:
    """A named space: procedural (with its layout), read from a ROS map (grid only), a
    SLAM-style map of another space (grid only; ``slam_of`` that space) or a drawn building
    (grid only; ``drawing`` its file, :mod:`neural_rmp.sim.maps.drawn`)."""

    name: str
    split: str  # train | holdout | novel | novel_tuning | slam | slam_train | train_wide |
                # drawn | map
    style: str  # home | office | hall | map (a SLAM map keeps its source's style)
    resolution: float = 0.05
    min_passage: float = 0.55
    map_path: str | None = None
    slam_of: Space | None = None
    conditioning: MapConditioning | None = None  # maps (ROS, SLAM, drawn) on load
    drawing: str | None = None


    @cached_property
    def layout(self) -> Layout | None:
        if self.map_path is not None or self.slam_of is not None or self.drawing is not None:
            return None
        return generate(self.name, self.style, self.min_passage)

    @cached_property
    def raw_floorplan(self) -> Floorplan:
        """The grid as written: the ROS or SLAM map before conditioning, or the rasterised
        layout."""
        if self.map_path is not None:
            return read_ros_map(self.map_path, name=self.name)
        if self.drawing is not None:
            return replace(read_drawing(self.drawing), name=self.name)
        if self.slam_of is not None:
            return cached_slam_map(self.slam_of, slam_style(self.name, self.resolution),
                                   self.name)
        return self.layout.rasterise(self.resolution, name=self.name)

    @cached_property
    def floorplan(self) -> Floorplan:
        """The grid the planner, the world and the laser use: maps conditioned
        (:mod:`neural_rmp.sim.conditioning`), procedural spaces as rasterised."""
        plan = self.raw_floorplan
        if self.conditioning is None or self.layout is not None:
            return plan
        return condition(plan, self.conditioning)[0]

    def building_to_map(self) -> tuple[np.ndarray, np.ndarray]:
        """(rotate (2, 2), shift (2,)) of a SLAM map: a point b (m) of the building it was
        drawn from lies at ``rotate @ b + shift`` in the map's frame; its rotation angle is
        ``atan2(rotate[1, 0], rotate[0, 0])``."""
        if self.slam_of is None:
            raise ValueError(f"{self.name} is not a SLAM map of a space")
        rotate, shift, _ = map_frame(self.slam_of.floorplan,
                                     slam_style(self.name, self.resolution))
        return rotate, shift

    @property
    def reporting_only(self) -> bool:
        """A holdout, novel or drawn space, or a map drawn from one: never driven during
        training."""
        return self.split in ("holdout", "novel", DRAWN) or (self.slam_of is not None
                                           and self.slam_of.reporting_only)


def map_conditioning(node=None) -> MapConditioning:
    """A ``map_conditioning`` config node (None: conf/map_conditioning/default.yaml) as
    :class:`MapConditioning`."""
    source = config_dir() / "map_conditioning" / "default.yaml"
    if node is None:
        node = OmegaConf.load(source)
    try:
        return MapConditioning(**OmegaConf.to_container(node))
    except (TypeError, ValueError) as exc:
        raise FloorplanError(f"config group map_conditioning ({source} or its overrides): "
                             f"{exc}") from None


def slam_style(name: str, resolution: float) -> SlamStyle:
    """The SLAM style of corpus map ``name``: its rotation, origin and artefacts' seed drawn
    from the name (the same name, the same map)."""
    rng = np.random.default_rng(stable_seed(f"slam/{name}"))
    return SlamStyle(resolution=resolution, rotation=float(rng.uniform(0.0, 2 * np.pi)),
                     origin=tuple(float(v) for v in rng.uniform(-40.0, 40.0, 2)),
                     seed=int(rng.integers(2**31)))


def cached_slam_map(source: Space, style: SlamStyle, name: str) -> Floorplan:
    """:func:`draw_slam_map`, kept as a ROS map under ``data/maps/`` (of the working directory,
    like the data profiles) keyed by the style and the drawing code this process runs (a
    changed style or slam.py draws it anew)."""
    key = hashlib.sha1((repr((source.name, style)) + SLAM_CODE).encode()).hexdigest()[:12]
    path = Path("data") / "maps" / f"{name}-{key}.yaml"
    if path.is_file():
        return read_ros_map(path, name=name)
    plan = draw_slam_map(source, style, name)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_ros_map(plan, path)
    return read_ros_map(path, name=name)


def registry() -> dict[str, Space]:
    """The procedural spaces (train, holdout, novel, novel_tuning, then train_wide's new ones),
    in config order."""
    cfg = OmegaConf.load(config_dir() / "spaces.yaml")
    check_ranges(cfg, "spaces")
    spaces = {}
    for split in SPLITS:
        for name, style in (cfg.get(split) or {}).items():
            spaces[str(name)] = Space(str(name), split, str(style), float(cfg.resolution),
                                      float(cfg.min_passage))
    for name, style, _ in wide_entries(cfg):
        spaces[name] = Space(name, WIDE, style, float(cfg.resolution), float(cfg.min_passage))
    return spaces


WIDE = "train_wide"
WIDE_SELECTION = re.compile(r"train_wide(?:_(?P<count>\d+))?")  # train_wide or train_wide_N


def wide_entries(cfg) -> list[tuple[str, str, float | None]]:
    """train_wide's new spaces in order, (name STYLE_wKK, style, SLAM resolution or None): the
    six styles in turn, round k's style i given as its SLAM-style map when (k + i) is a
    multiple of ``slam_every`` (a share 1/slam_every, every style in turn), at the
    ``slam_resolutions`` in turn."""
    node = cfg.get(WIDE) or {}
    styles = [str(s) for s in node.get("styles", [])]
    every = int(node.get("slam_every", 0))
    resolutions = [float(r) for r in node.get("slam_resolutions", [])]
    out = []
    for k in range(int(node.get("per_style", 0))):
        for i, style in enumerate(styles):
            turn = k + i
            slam = (resolutions[(turn // every) % len(resolutions)]
                    if every and resolutions and turn % every == 0 else None)
            out.append((f"{style}_w{k + 1:02d}", style, slam))
    return out


def wide_selection(count: int | None, conditioning: MapConditioning) -> list[Space]:
    """``train_wide_N``: the train spaces, then train_wide's new spaces (procedural or their
    SLAM-style maps), the first ``count`` of them (None: all)."""
    cfg = OmegaConf.load(config_dir() / "spaces.yaml")
    procedural = registry()
    chosen = [s for s in procedural.values() if s.split == "train"]
    for name, _, slam in wide_entries(cfg):
        origin = procedural[name]
        chosen.append(origin if slam is None else slam_space(origin, slam, "slam_train",
                                                               conditioning))
    if count is not None and not 1 <= count <= len(chosen):
        raise FloorplanError(f"train_wide_{count}: conf/spaces.yaml's train_wide holds "
                             f"{len(chosen)} spaces (train_wide_1 ... train_wide_{len(chosen)})")
    return chosen[:count]


SLAM_SPLITS = {"slam": "spaces", "slam_train": "tuning"}  # split: its list in spaces.yaml


def slam_space(origin: Space, resolution: float, split: str,
               conditioning: MapConditioning) -> Space:
    """``slam_SPACE_CM``: the SLAM-style map of procedural space ``origin`` at ``resolution``
    m per cell, in ``split``, conditioned by ``conditioning`` on load."""
    name = f"slam_{origin.name}_{round(100 * float(resolution)):02d}"
    return Space(name, split, origin.style, float(resolution), origin.min_passage,
                 slam_of=origin, conditioning=conditioning)


def slam_corpus(conditioning: MapConditioning | None = None) -> dict[str, Space]:
    """The SLAM-style maps of conf/spaces.yaml's ``slam`` section, ``slam_SPACE_CM``: split
    ``slam`` (of holdout and novel spaces, for reporting) and ``slam_train`` (of train spaces, for
    tuning), conditioned by ``conditioning`` (None: :func:`map_conditioning`'s default)."""
    cfg = OmegaConf.load(config_dir() / "spaces.yaml")
    procedural = registry()
    conditioning = map_conditioning() if conditioning is None else conditioning
    corpus = cfg.get("slam") or {}
    out = {}
    for split, key in SLAM_SPLITS.items():
        for source in corpus.get(key, []):
            origin = procedural.get(str(source))
            if origin is None:
                raise FloorplanError(f"{config_dir() / 'spaces.yaml'}: slam.{key} names "
                                     f"{source!r}, not a space of the file")
            for resolution in corpus.get("resolutions", []):
                space = slam_space(origin, resolution, split, conditioning)
                out[space.name] = space
    return out


SLAM_NAME = re.compile(r"slam_(?P<source>.+)_(?P<cm>\d{2,3})")  # slam_SPACE_CM


def slam_map_named(name: str, conditioning: MapConditioning) -> Space | None:
    """``slam_SPACE_CM``, the SLAM-style map of any procedural space of conf/spaces.yaml drawn at
    CM cm per cell, whether or not the ``slam`` section lists it (split ``slam`` when SPACE is
    reporting-only, else ``slam_train``); None when ``name`` has another form or SPACE is not a
    space of the file."""
    match = SLAM_NAME.fullmatch(name)
    origin = registry().get(match["source"]) if match else None
    if origin is None:
        return None
    resolution = int(match["cm"]) / 100
    if resolution <= 0:
        return None
    split = "slam" if origin.reporting_only else "slam_train"
    return replace(slam_space(origin, resolution, split, conditioning), name=name)


DRAWN = "drawn"


def drawn_spaces(conditioning: MapConditioning | None = None) -> dict[str, Space]:
    """``drawn_NAME``: the buildings drawn by hand in conf/drawn/NAME.yaml (split ``drawn``,
    for reporting only), conditioned as maps by ``conditioning``."""
    conditioning = map_conditioning() if conditioning is None else conditioning
    out = {}
    for path in sorted((config_dir() / DRAWN).glob("*.yaml")):
        name = f"drawn_{path.stem}"
        out[name] = Space(name, DRAWN, DRAWN, conditioning=conditioning, drawing=str(path))
    return out


def named_spaces(conditioning: MapConditioning | None = None) -> dict[str, Space]:
    """Every space a name selects: :func:`registry`, :func:`slam_corpus`, then
    :func:`drawn_spaces`."""
    return {**registry(), **slam_corpus(conditioning), **drawn_spaces(conditioning)}


def resolve_spaces(selection: str | list[str] | tuple[str, ...],
                   conditioning: MapConditioning | None = None) -> list[Space]:
    """``train``, ``holdout``, ``novel``, ``all`` (train and holdout), ``slam`` /
    ``slam_train`` (the SLAM-style corpora), ``train_wide`` / ``train_wide_N`` (the train
    spaces and more of every style, :func:`wide_selection`), ``drawn`` (the hand-drawn
    buildings), space names (``slam_SPACE_CM``
    too, for any procedural SPACE: :func:`slam_map_named`) or paths to ROS map YAML files →
    spaces; maps conditioned by ``conditioning`` (None: conf/map_conditioning/default.yaml)."""
    conditioning = map_conditioning() if conditioning is None else conditioning
    known = named_spaces(conditioning)
    items = [selection] if isinstance(selection, str) else list(selection)
    out: list[Space] = []
    for item in items:
        item = str(item)
        if item in (*SPLITS, *SLAM_SPLITS, DRAWN):
            out += [s for s in known.values() if s.split == item]
        elif (wide := WIDE_SELECTION.fullmatch(item)) is not None:
            count = wide["count"]
            out += wide_selection(None if count is None else int(count), conditioning)
        elif item == "all":
            out += [s for s in known.values() if s.split in ("train", "holdout")]
        elif item in known:
            out.append(known[item])
        elif (drawn := slam_map_named(item, conditioning)) is not None:
            out.append(drawn)
        elif item.endswith((".yaml", ".yml")):
            path = Path(item)
            if not path.is_file():
                raise FloorplanError(f"{path}: map YAML file does not exist")
            out.append(Space(path.stem, "map", "map", map_path=str(path),
                             conditioning=conditioning))
        else:
            names = ", ".join(n for n, s in known.items() if s.split in SPLITS)
            raise FloorplanError(f"unknown space {item!r}: expected train, holdout, novel, "
                                 f"novel_tuning, all, slam, slam_train, train_wide[_N], drawn, "
                                 f"a name from conf/spaces.yaml ({names}), slam_SPACE_CM (the "
                                 f"SLAM-style map of SPACE at CM cm per cell), drawn_NAME "
                                 f"(conf/drawn/NAME.yaml) or a map .yaml")
    return out


def narrowest_passage(space: Space) -> float | None:
    """Width (m) of the narrowest passage one must pass to visit every room: twice the largest
    clearance r such that all rooms and doors stay connected through cells with clearance ≥ r.
    None for ROS maps (no rooms are known)."""
    if space.layout is None:
        return None
    plan = space.floorplan
    clearance = clearance_map(plan)
    lo, hi = 0.0, 1.5
    if not connected_at(space.layout, plan, clearance, lo + 1e-9):
        return 0.0
    for _ in range(12):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if connected_at(space.layout, plan, clearance, mid) else (lo, mid)
    return round(2.0 * lo, 2)


def space_stats(space: Space) -> dict:
    """Free area, rooms, doors, narrowest passage and clutter of a space."""
    plan = space.floorplan
    stats: dict = {"name": space.name, "split": space.split, "style": space.style,
                   "free_area_m2": round(plan.free_area, 1)}
    layout = space.layout
    if layout is None:
        stats.update(rooms=None, doors=None, door_width_min_m=None, narrowest_passage_m=None,
                     furniture=None, clutter=None, clutter_cover_pct=None)
        return stats
    widths = [d.width for d in layout.doors]
    furniture = [b for b in layout.boxes if b.kind == "furniture"]
    clutter = [b for b in layout.boxes if b.kind == "clutter"] + list(layout.cylinders)
    covered = sum(b.sx * b.sy for b in furniture + [b for b in layout.boxes
                                                    if b.kind == "clutter"])
    covered += sum(np.pi * c.radius**2 for c in layout.cylinders)
    floor = plan.free_area + covered
    stats.update(rooms=len(layout.rooms), doors=len(layout.doors),
                 door_width_min_m=round(min(widths), 2) if widths else None,
                 door_width_mean_m=round(float(np.mean(widths)), 2) if widths else None,
                 narrowest_passage_m=narrowest_passage(space), furniture=len(furniture),
                 clutter=len(clutter), clutter_cover_pct=round(100 * covered / floor, 1))
    return stats


def main(argv: list[str] | None = None) -> None:
    from neural_rmp.io import save_figure, write_json
    from neural_rmp.sim.maps.atlas import atlas_figure

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--split", default="all",
                        help="all | train | holdout | novel | novel_tuning | slam | slam_train "
                             "| names | maps")
    parser.add_argument("--atlas", type=Path, default=Path("spaces_atlas.png"))
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    spaces = resolve_spaces(args.split.split(","))
    rows = [space_stats(s) for s in spaces]
    cols = ["name", "split", "style", "free_area_m2", "rooms", "doors", "door_width_min_m",
            "narrowest_passage_m", "furniture", "clutter", "clutter_cover_pct"]
    heads = ["space", "split", "style", "free m²", "rooms", "doors", "door min (m)",
             "narrowest (m)", "furniture", "clutter", "cover %"]
    widths = [max(len(h), *(len(str(r[c])) for r in rows)) for h, c in zip(heads, cols,
                                                                             strict=True)]
    print("  ".join(h.rjust(w) for h, w in zip(heads, widths, strict=True)))
    for r in rows:
        print("  ".join(str(r[c]).rjust(w) for c, w in zip(cols, widths, strict=True)))
    save_figure(atlas_figure(spaces, rows), args.atlas)
    print(f"atlas: {args.atlas}")
    if args.json:
        write_json(args.json, {"spaces": rows})


if __name__ == "__main__":
    main()

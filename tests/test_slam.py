"""SLAM-style maps: what a simulated mapping robot writes agrees with the space it mapped, each
artefact does what it says, and the corpus is a selection of its own that training never
drives."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from neural_rmp.config import ConfigError, compose
from neural_rmp.scene import Scene
from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, UNKNOWN, FloorplanError
from neural_rmp.sim.slam import SlamStyle, draw_slam_map, map_frame
from neural_rmp.sim.spaces import map_conditioning, named_spaces, resolve_spaces, slam_map_named
from neural_rmp.training.driving import ClosedLoopCallback

CLEAN = SlamStyle(resolution=0.05, rotation=0.7, origin=(-13.0, 21.5), pass_through=0.0,
                  wall_dropout=0.0, specks=0, seed=4)


@pytest.fixture(scope="module")
def home():
    [space] = resolve_spaces(["home_h1"])
    return space


@pytest.fixture(scope="module")
def clean(home):
    return draw_slam_map(home, CLEAN, "clean")


def building_cells(truth, plan, style):
    """For every map cell centre: the truth grid's value at that building point (UNKNOWN off
    the truth grid)."""
    rotate, shift, _ = map_frame(truth, style)
    rows, cols = np.indices(plan.shape)
    centres = plan.cell_to_world(np.stack((rows, cols), -1))
    building = (centres - shift) @ rotate  # inverse of the rotation
    cells = truth.world_to_cell(building)
    inside = truth.inside(cells)
    values = np.full(plan.shape, UNKNOWN, dtype=np.int8)
    values[inside] = truth.grid[cells[inside][:, 0], cells[inside][:, 1]]
    return values


def near(mask: np.ndarray) -> np.ndarray:
    """Cells within one cell (8-neighbourhood) of ``mask``."""
    out = mask.copy()
    for dr in (-1, 0, 1):
        for dc in (-1, 0, 1):
            out |= np.roll(np.roll(mask, dr, 0), dc, 1)
    return out


def test_a_clean_map_is_the_space_rotated_and_shifted(home, clean):
    truth = home.floorplan
    assert clean.origin == (-13.0, 21.5, 0.0) and clean.resolution == 0.05
    under = building_cells(truth, clean, CLEAN)
    free = clean.grid == FREE
    # what the mapper calls free is free in the building, or next to it (a rotated cell
    # whose centre falls just inside a wall)
    assert (under[free] == FREE).mean() > 0.97
    assert near(under == FREE)[free].mean() > 0.999
    # it mapped nearly all of the building's free floor (ray shadows stay unknown)
    assert free.sum() * 0.05**2 == pytest.approx(truth.free_area, rel=0.12)
    # occupied cells lie on or next to the building's obstacles
    assert near(under != FREE)[clean.grid == OCCUPIED].mean() > 0.99
    # beyond the outer walls nothing was seen
    assert (clean.grid[under == UNKNOWN] != FREE).mean() > 0.999


def test_the_mapping_tour_maps_every_room():
    for name in ("slam_home_h1_05", "slam_lab_n1_10"):
        space = named_spaces()[name]
        rotate, shift = space.building_to_map()
        plan = space.raw_floorplan
        free = plan.cell_to_world(np.argwhere(plan.grid == FREE))
        for x0, y0, x1, y1 in space.slam_of.layout.rooms:
            corners = np.array([[x0, y0], [x1, y1]]) @ rotate.T + shift
            centre = corners.mean(axis=0)
            # a good share of every room's floor was seen
            inside = np.linalg.norm(free - centre, axis=1) < 0.4 * min(x1 - x0, y1 - y0)
            assert inside.sum() * plan.resolution**2 > 0.3 * (0.4 * min(x1 - x0, y1 - y0))**2


def test_each_artefact_does_what_it_says(home, clean):
    truth = home.floorplan
    through = draw_slam_map(home, replace(CLEAN, pass_through=0.02), "through")
    outside = building_cells(truth, through, CLEAN) == UNKNOWN
    rays = (through.grid == FREE) & outside
    assert rays.sum() > 50 and ((clean.grid == FREE) & outside).sum() < 5
    broken = draw_slam_map(home, replace(CLEAN, wall_dropout=0.2), "broken")
    ratio = (broken.grid == OCCUPIED).sum() / (clean.grid == OCCUPIED).sum()
    assert ratio == pytest.approx(0.8, abs=0.03)
    specks = draw_slam_map(home, replace(CLEAN, specks=200), "specks")
    changed = (specks.grid != clean.grid) & (clean.grid == FREE)
    assert 200 <= changed.sum() <= 4 * 200
    assert (specks.grid[changed] == UNKNOWN).mean() == pytest.approx(0.75, abs=0.12)
    coarse = draw_slam_map(home, replace(CLEAN, resolution=0.10), "coarse")
    assert coarse.shape[0] == pytest.approx(clean.shape[0] / 2, abs=1)


def test_the_corpus_is_its_own_selection_and_never_trained_on():
    corpus = resolve_spaces("slam")
    names = {s.name for s in corpus}
    assert {"slam_home_h1_03", "slam_home_h1_05", "slam_hall_h1_10", "slam_lab_n1_05"} <= names
    assert len(corpus) == 24 and all(s.split == "slam" and s.reporting_only for s in corpus)
    assert not names & {s.name for s in resolve_spaces("all")}
    assert named_spaces()["slam_office_h2_10"].resolution == 0.10
    with pytest.raises(ConfigError, match="holdout spaces"):
        ClosedLoopCallback(spaces=["slam_home_h1_10"]).spaces_of(
            compose("train", ["experiment=smoke"]))


def test_the_tuning_corpus_maps_train_spaces_and_may_be_trained_on():
    tuning = resolve_spaces("slam_train")
    assert len(tuning) == 24 and all(s.split == "slam_train" for s in tuning)
    assert all(s.slam_of.split in ("train", "novel_tuning") and not s.reporting_only
               for s in tuning)
    assert {s.style for s in tuning} == {"home", "office", "hall", "corridor", "openplan", "lab"}
    assert not {s.name for s in tuning} & {s.name for s in resolve_spaces("slam")}
    ClosedLoopCallback(spaces=["slam_home_01_10"]).spaces_of(compose("train", ["experiment=smoke"]))


def test_conditioning_is_a_config_group_the_command_line_overrides():
    cfg = compose("evaluate", ["map_conditioning.speck_area=0.05",
                               "map_conditioning.min_passage=0.5", "spaces=[slam_home_01_10]"])
    [space] = resolve_spaces(["slam_home_01_10"], map_conditioning(cfg.map_conditioning))
    assert space.conditioning.speck_area == 0.05
    scene = Scene.from_config(cfg, space)
    assert scene.planner.params.inflation_radius == pytest.approx(0.25)
    assert Scene.from_config(cfg, resolve_spaces(["home_01"])[0]).planner.params \
        .inflation_radius == pytest.approx(float(cfg.planner.inflation_radius))  # not a map
    with pytest.raises(FloorplanError, match=r"map_conditioning.*min_passage"):
        map_conditioning(compose("evaluate", ["map_conditioning.min_passage=-1"]
                                 ).map_conditioning)


def test_corpus_maps_are_drawn_once_and_read_back(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    first = named_spaces()["slam_home_h2_10"].floorplan
    files = list((tmp_path / "data" / "maps").glob("slam_home_h2_10-*.yaml"))
    assert len(files) == 1
    again = named_spaces()["slam_home_h2_10"].floorplan
    assert np.array_equal(first.grid, again.grid) and first.origin == again.origin
    assert (first.grid == FREE).sum() > 1000


def test_building_episodes_are_the_same_pairs_whatever_the_conditioning():
    from neural_rmp.eval.closed_loop import evaluation_episodes, with_unreachable
    from neural_rmp.eval.metrics import summarise
    from neural_rmp.sim.conditioning import MapConditioning

    cfg = compose("evaluate", ["episodes=12", "seed=5"])
    default, blocked = (resolve_spaces(["slam_home_01_10"], MapConditioning(min_passage=mp))[0]
                        for mp in (None, 3.0))
    pairs = evaluation_episodes(cfg, default, Scene.from_config(cfg, default))
    walled = evaluation_episodes(cfg, blocked, Scene.from_config(cfg, blocked))
    assert [p.start for p, _ in pairs] == [p.start for p, _ in walled]
    assert [p.goal for p, _ in pairs] == [p.goal for p, _ in walled]
    # the building's free starts land on the map's free space, and the map joins most pairs
    plan = default.floorplan
    starts = plan.world_to_cell(np.array([p.start[:2] for p, _ in pairs]))
    assert (plan.grid[starts[:, 0], starts[:, 1]] == FREE).mean() >= 0.9
    assert sum(joined for _, joined in pairs) >= 10
    # a map whose planner passes nothing: every pair unreachable, none driven
    assert not any(joined for _, joined in walled)
    summary = summarise(with_unreachable(walled, []), 0.1)
    assert summary["unreachable"] == 1.0 and summary["reached"] == 0.0
    # slam_episodes=map: drawn on the map itself, all joined
    on_map = evaluation_episodes(compose("evaluate", ["episodes=12", "seed=5",
                                                      "slam_episodes=map"]),
                                 default, Scene.from_config(cfg, default))
    assert all(joined for _, joined in on_map)


def test_a_pair_with_an_end_the_map_never_saw_counts_as_unmapped_not_unreachable():
    """An unjoined pair with its goal on an unknown cell (or off the grid) of the map as written
    is unmapped; one whose ends the map shows is unreachable; old summaries without the
    outcome still aggregate."""
    from neural_rmp.eval.closed_loop import with_unreachable
    from neural_rmp.eval.metrics import aggregate_runs, summarise
    from neural_rmp.sim.planning.episodes import EpisodeSpec

    cfg = compose("evaluate", [])
    space = resolve_spaces(["slam_home_01_10"])[0]
    scene = Scene.from_config(cfg, space)
    plan = space.raw_floorplan
    unknown, free = (plan.cell_to_world(np.argwhere(plan.grid == v)[0]) for v in (UNKNOWN, FREE))
    off_grid = plan.cell_to_world(np.array([-5, -5]))

    def spec(goal):
        return EpisodeSpec((*free, 0.0), (float(goal[0]), float(goal[1])), np.array([free, goal]))

    pairs = [(spec(unknown), False), (spec(free), False), (spec(off_grid), False)]
    assert [scene.off_map(p) for p, _ in pairs] == [True, False, True]
    results = with_unreachable(pairs, [], scene.off_map)
    assert [r.outcome for r in results] == ["unmapped", "unreachable", "unmapped"]
    summary = summarise(results, 0.1)
    assert summary["unmapped"] == 2 / 3 and summary["unreachable"] == 1 / 3
    old = {k: v for k, v in summary.items() if not k.startswith("unmapped")}
    both = aggregate_runs([{"spaces": {"m": summary}, "mean": summary},
                           {"spaces": {"m": old}, "mean": old}])
    assert both["mean"]["unmapped"] == 1 / 3


def test_evaluate_counts_pairs_a_map_cannot_join_as_unreachable(tmp_path):
    from neural_rmp.eval.closed_loop import evaluate

    cfg = compose("evaluate", ["spaces=[slam_home_01_10]", "episodes=3", "seed=2",
                               "map_conditioning.min_passage=3.0", "plot_episodes=3",
                               f"output_dir={tmp_path}"])
    metrics = evaluate(cfg)
    assert metrics["mean"]["unreachable"] == 1.0 and metrics["mean"]["reached"] == 0.0
    rows = metrics["spaces"]["slam_home_01_10"]["rows"]
    assert [r["outcome"] for r in rows] == ["unreachable"] * 3
    assert (tmp_path / "trajectories_slam_home_01_10.png").is_file()


def test_any_named_space_has_a_slam_map_by_name_at_any_resolution():
    """slam_SPACE_CM resolves for spaces the corpus lists not, keeps the reporting rule of its
    source, and draws the same map as the corpus for a listed name; other names stay errors."""
    extra, reported = resolve_spaces(["slam_openplan_t3_10", "slam_home_h1_07"])
    assert (extra.split, extra.slam_of.name) == ("slam_train", "openplan_t3")
    assert extra.resolution == 0.10
    assert not extra.reporting_only and extra.conditioning is not None
    assert reported.split == "slam" and reported.reporting_only and reported.resolution == 0.07
    listed = named_spaces()["slam_home_01_05"]
    assert slam_map_named("slam_home_01_05", map_conditioning()) == listed
    for bad in ("slam_castle_01_10", "slam_home_01_00", "slam_home_01_x"):
        with pytest.raises(FloorplanError, match="unknown space"):
            resolve_spaces([bad])

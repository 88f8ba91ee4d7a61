"""SLAM-style maps: what a simulated mapping robot writes agrees with the space it mapped, each
artefact does what it says, and the corpus is a selection of its own that training never
drives."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from neural_rmp.config import ConfigError, compose
from neural_rmp.sim.floorplan import FREE, OCCUPIED, UNKNOWN
from neural_rmp.sim.slam import SlamStyle, draw_slam_map, map_frame
from neural_rmp.sim.spaces import named_spaces, resolve_spaces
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
    assert {"slam_home_h1_03", "slam_home_h1_05", "slam_hall_h1_10"} <= names
    assert len(corpus) == 15 and all(s.split == "slam" and s.reporting_only for s in corpus)
    assert not names & {s.name for s in resolve_spaces("all")}
    assert named_spaces()["slam_office_h2_10"].resolution == 0.10
    with pytest.raises(ConfigError, match="holdout spaces"):
        ClosedLoopCallback(spaces=["slam_home_h1_10"]).scenes(compose("train",
                                                                      ["experiment=smoke"]))


def test_corpus_maps_are_drawn_once_and_read_back(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    first = named_spaces()["slam_home_h2_10"].floorplan
    files = list((tmp_path / "data" / "maps").glob("slam_home_h2_10-*.yaml"))
    assert len(files) == 1
    again = named_spaces()["slam_home_h2_10"].floorplan
    assert np.array_equal(first.grid, again.grid) and first.origin == again.origin
    assert (first.grid == FREE).sum() > 1000

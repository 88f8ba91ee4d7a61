"""Procedural spaces: determinism, realistic statistics, connectivity, registry and bad names."""

from __future__ import annotations

import numpy as np
import pytest

from neural_rmp.sim.maps.floorplan import FREE, Floorplan, FloorplanError
from neural_rmp.sim.maps.generator import STYLES, generate
from neural_rmp.sim.maps.rosmap import write_ros_map
from neural_rmp.sim.spaces import SLAM_SPLITS, registry, resolve_spaces, space_stats


def test_same_name_same_space_and_different_names_differ():
    a = generate("home_01", "home").rasterise()
    b = generate("home_01", "home").rasterise()
    np.testing.assert_array_equal(a.grid, b.grid)
    c = generate("home_02", "home").rasterise()
    assert a.grid.shape != c.grid.shape or not np.array_equal(a.grid, c.grid)
    with pytest.raises(ValueError, match="unknown space style"):
        generate("x", "castle")


def test_registry_has_15_train_5_holdout_3_novel_and_7_novel_tuning_spaces():
    spaces = registry()
    splits = [s.split for s in spaces.values()]
    assert splits.count("train") == 15 and splits.count("holdout") == 5
    assert splits.count("novel") == 3 and splits.count("novel_tuning") == 7
    assert {s.style for s in spaces.values()} == set(STYLES)
    assert len(resolve_spaces("holdout")) == 5 and len(resolve_spaces(["train"])) == 15


# train_wide's new spaces: the first of each style here, all of them in the slow suite
WIDE_NEW = [n for n, s in registry().items() if s.split == "train_wide"]
WIDE_FIRST = [n for n in WIDE_NEW if n.endswith("_w01")]


@pytest.mark.parametrize("name", sorted(n for n, s in registry().items()
                                        if s.split != "train_wide") + WIDE_FIRST)
def test_every_space_is_a_realistic_connected_building(name):
    space = registry()[name]
    stats = space_stats(space)
    assert 50.0 <= stats["free_area_m2"] <= 400.0
    assert stats["rooms"] >= 4 and stats["doors"] >= stats["rooms"] - 1  # a spanning tree
    widths = [d.width for d in space.layout.doors]
    assert min(widths) >= 0.7 - 1e-9 and max(widths) <= 1.2 + 1e-9
    # Every room is reachable through passages no narrower than the configured minimum.
    assert stats["narrowest_passage_m"] >= space.min_passage - 0.05
    assert stats["narrowest_passage_m"] <= 1.2  # doors are the bottleneck, as in real homes
    assert stats["furniture"] + stats["clutter"] >= 5


def test_train_and_holdout_layouts_differ():
    plans = {name: s.floorplan.grid for name, s in registry().items()}
    holdout = [n for n, s in registry().items() if s.split == "holdout"]
    for h in holdout:
        for t, grid in plans.items():
            if t != h:
                assert grid.shape != plans[h].shape or not np.array_equal(grid, plans[h])


def test_ros_map_as_space_and_unknown_names(tmp_path):
    grid = np.full((40, 60), FREE)
    grid[[0, -1], :] = 100
    grid[:, [0, -1]] = 100
    path = write_ros_map(Floorplan(grid, 0.05), tmp_path / "lab.yaml")
    (space,) = resolve_spaces([str(path)])
    assert space.split == "map" and space.floorplan.free_area == pytest.approx(38 * 58 * 0.0025)
    assert space_stats(space)["rooms"] is None
    with pytest.raises(FloorplanError, match="unknown space 'kitchen_9'"):
        resolve_spaces(["kitchen_9"])
    with pytest.raises(FloorplanError, match="does not exist"):
        resolve_spaces([str(tmp_path / "missing.yaml")])


def test_spaces_command_writes_atlas(tmp_path, capsys):
    from neural_rmp.sim.spaces import main

    main(["--split", "home_h1,office_h1", "--atlas", str(tmp_path / "atlas.png"),
          "--json", str(tmp_path / "stats.json")])
    out = capsys.readouterr().out
    assert "home_h1" in out and "narrowest" in out
    assert (tmp_path / "atlas.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "stats.json").exists()


@pytest.mark.parametrize("seed_name", ["n1", "t7", "q3"])
def test_the_novel_building_types_are_what_they_say(seed_name):
    corridor = generate(f"corridor_{seed_name}", "corridor")
    x0, _, x1, _ = corridor.bounds
    assert x1 - x0 >= 26.0
    hall = corridor.rooms[0]
    onto_corridor = [d for d in corridor.doors if d.axis == "x"
                     and min(abs(d.y - hall[1]), abs(d.y - hall[3])) < 1e-6]
    assert len(onto_corridor) == len(corridor.rooms) - 1  # every side room opens onto it
    openplan = generate(f"openplan_{seed_name}", "openplan")
    desks = [b for b in openplan.boxes if b.kind == "furniture" and b.sy == pytest.approx(1.6)
             and 2.8 - 1e-9 <= b.sx <= 4.2 + 1e-9]
    assert len(desks) >= 4
    lab = generate(f"lab_{seed_name}", "lab")
    home = generate(f"home_{seed_name}", "home")

    def clutter_per_m2(layout):
        items = len([b for b in layout.boxes if b.kind == "clutter"]) + len(layout.cylinders)
        return items / layout.rasterise().free_area

    assert clutter_per_m2(lab) > 1.5 * clutter_per_m2(home)


def test_novel_spaces_are_reporting_only_and_not_in_all():
    novel = resolve_spaces("novel")
    assert {s.style for s in novel} == {"corridor", "openplan", "lab"}
    assert all(s.reporting_only for s in novel)
    assert not {s.name for s in novel} & {s.name for s in resolve_spaces("all")}


def test_novel_tuning_spaces_are_new_layouts_of_the_novel_types_for_tuning_only():
    tuning = resolve_spaces("novel_tuning")
    assert {s.style for s in tuning} == {"corridor", "openplan", "lab"}
    assert not any(s.reporting_only for s in tuning)  # tuned on, so never reported
    assert not {s.name for s in tuning} & {s.name for s in resolve_spaces(["all", "novel"])}
    novel = {s.style: s for s in resolve_spaces("novel")}
    for space in tuning:  # the same type, another building
        other = novel[space.style].floorplan.grid
        assert space.floorplan.grid.shape != other.shape or (space.floorplan.grid != other).any()


@pytest.mark.slow  # about a minute: every train_wide space's statistics
@pytest.mark.parametrize("name", [n for n in WIDE_NEW if n not in WIDE_FIRST])
def test_every_wide_training_space_is_a_realistic_connected_building(name):
    test_every_space_is_a_realistic_connected_building(name)


def test_the_wide_training_set_never_names_a_reporting_or_tuning_space():
    """train_wide (and each of its SLAM maps' buildings) shares no name with the holdout,
    novel, novel_tuning or SLAM corpora (nor their buildings): its layouts are new."""
    wide = resolve_spaces("train_wide")
    training = {s.name for s in wide} | {s.slam_of.name for s in wide if s.slam_of is not None}
    kept_apart = [*resolve_spaces(["holdout", "novel", "novel_tuning"]),
                  *resolve_spaces(list(SLAM_SPLITS))]
    apart = {s.name for s in kept_apart} | {s.slam_of.name for s in kept_apart
                                            if s.slam_of is not None}
    train = {s.name for s in resolve_spaces("train")}
    assert apart.isdisjoint(training - train), sorted(apart & training)
    assert not any(s.reporting_only for s in wide)
    assert train <= training and len(wide) == 105


def test_train_wide_n_is_the_train_spaces_then_every_style_in_turn():
    assert [s.name for s in resolve_spaces("train_wide_15")] == \
        [s.name for s in resolve_spaces("train")]
    ninety = resolve_spaces("train_wide_90")
    assert len(ninety) == 90 and len({s.name for s in ninety}) == 90
    new = ninety[15:]
    styles = [s.style for s in new]
    assert all(styles.count(style) in (12, 13) for style in STYLES)
    slam = [s for s in new if s.slam_of is not None]
    assert len(slam) == 25 and {s.style for s in slam} == set(STYLES)
    assert {s.resolution for s in slam} == {0.05, 0.10}
    assert all(s.slam_of.split == "train_wide" for s in slam)
    assert [s.name for s in resolve_spaces("train_wide_45")] == [s.name for s in ninety[:45]]
    with pytest.raises(FloorplanError, match="holds 105 spaces"):
        resolve_spaces("train_wide_106")

"""Hand-drawn buildings (neural_rmp.sim.maps.drawn, conf/drawn/): the shapes land where and as thick
as drawn, bad drawings are one clear error naming the file, the maps read back through
map_server's format, and the drawn split is for reporting only."""

from __future__ import annotations

import numpy as np
import pytest

from neural_rmp.config import ConfigError, compose
from neural_rmp.data.generate import training_spaces
from neural_rmp.limits import MAX_MAP_CELLS
from neural_rmp.scene import Scene
from neural_rmp.sim.maps.drawn import main, read_drawing, render_drawing
from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, UNKNOWN, FloorplanError
from neural_rmp.sim.maps.rosmap import read_ros_map
from neural_rmp.sim.spaces import resolve_spaces

BOX = {"name": "box", "resolution": 0.05, "size": [10.0, 8.0],
       "outline": [[1.0, 1.0], [9.0, 1.0], [9.0, 7.0], [1.0, 7.0]], "outline_thickness": 0.2}


def occupied_at(plan, x: float, y: float) -> bool:
    row, col = int(y / plan.resolution), int(x / plan.resolution)
    return bool(plan.grid[row, col] == OCCUPIED)


def test_shapes_land_where_and_as_thick_as_drawn():
    drawing = {**BOX, "walls": [{"points": [[5.0, 1.0], [5.0, 4.0]], "thickness": 0.3}],
               "boxes": [[3.0, 5.0, 1.0, 0.4, 90.0]], "circles": [[7.0, 5.0, 0.5]],
               "arcs": [[7.0, 2.5, 1.0, 0.0, 90.0, 0.1]]}
    plan = render_drawing(drawing)
    grid = plan.grid
    assert grid[2, 2] == UNKNOWN and grid[40, 60] == FREE  # outside / inside the outline
    assert occupied_at(plan, 1.0, 4.0) and not occupied_at(plan, 1.3, 4.0)
    row = grid[int(2.5 / 0.05)]  # across the wall at y = 2.5: 0.3 m = 6 cells
    wall = np.flatnonzero(row[80:120] == OCCUPIED)
    assert 6 <= len(wall) <= 7 and abs(80 + wall.mean() - 5.0 / 0.05 + 0.5) <= 1
    assert not occupied_at(plan, 5.0, 4.5)  # the wall ends where drawn
    # a 1.0 × 0.4 m box turned 90°: 0.4 m along x, 1.0 m along y
    assert occupied_at(plan, 3.0, 5.45) and not occupied_at(plan, 3.3, 5.0)
    disc = (grid[80:120, 120:160] == OCCUPIED).sum() * 0.05 ** 2
    assert disc == pytest.approx(np.pi * 0.25, rel=0.08)
    assert occupied_at(plan, 8.0, 2.5) and occupied_at(plan, 7.0, 3.5)  # the arc's ends
    assert not occupied_at(plan, 6.0, 2.5)  # the arc is a quarter: not round to 180°


@pytest.mark.parametrize(("change", "message"), [
    ({"size": [10.0]}, "size must be a list of 2 numbers"),
    ({"size": [5e3, 5e3]}, f"{MAX_MAP_CELLS} cells allowed"),
    ({"resolution": 0.001}, "resolution must lie in"),
    ({"outline": [[0, 0]]}, "outline must be a list of 2 to"),
    ({"boxes": [[1, 2, 3]]}, r"boxes\[0\] must be a list of 5 numbers"),
    ({"circles": [[1, 2, "wide"]]}, r"circles\[0\] must hold numbers"),
    ({"walls": [{"points": [[0, 0], [1, float("nan")]]}]}, "must be finite"),
])
def test_a_bad_drawing_is_one_error_naming_it(change, message):
    with pytest.raises(FloorplanError, match=message):
        render_drawing({**BOX, **change}, "my.yaml")


def test_a_drawing_file_is_data_and_reads_back_as_a_ros_map(tmp_path, capsys):
    hostile = tmp_path / "hostile.yaml"
    hostile.write_text("name: !!python/object/apply:os.system ['touch pwned']\nsize: [1, 1]\n")
    with pytest.raises(FloorplanError, match=r"hostile\.yaml"):
        read_drawing(hostile)
    assert not (tmp_path / "pwned").exists()
    with pytest.raises(FloorplanError, match="does not exist"):
        read_drawing(tmp_path / "none.yaml")
    [drawing] = [p for p in resolve_spaces("drawn") if p.name == "drawn_loft"]
    main([drawing.drawing, "--out", str(tmp_path)])
    assert "loft.yaml" in capsys.readouterr().out
    back = read_ros_map(tmp_path / "loft.yaml")
    np.testing.assert_array_equal(back.grid, read_drawing(drawing.drawing).grid)


def test_the_drawn_buildings_are_for_reporting_and_drivable():
    spaces = resolve_spaces("drawn")
    assert [s.name for s in spaces] == ["drawn_atrium", "drawn_clinic", "drawn_loft",
                                        "drawn_warehouse"]
    assert all(s.reporting_only and s.layout is None for s in spaces)
    cfg = compose("train", ["experiment=smoke", "data.spaces=drawn"])
    with pytest.raises(ConfigError, match="reporting only"):
        training_spaces(cfg)
    evaluation = compose("evaluate", [])
    for space in spaces:
        episodes = Scene.from_config(evaluation, space).episodes(10, 0)
        assert len(episodes) == 10 and min(e.path_length for e in episodes) >= 3.0

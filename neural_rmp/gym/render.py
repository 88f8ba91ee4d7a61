"""The environments' top-down picture: the map, each car's planned path, goal, laser end points
and outline (its control points in outline order), drawn with OpenCV."""

from __future__ import annotations

import cv2
import numpy as np

from neural_rmp.rmp.vehicle import Vehicle
from neural_rmp.rollout import Observation
from neural_rmp.sim.maps.atlas import floorplan_image
from neural_rmp.sim.maps.floorplan import Floorplan

COLOURS = [(31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40), (148, 103, 189),
           (140, 86, 75), (227, 119, 194), (127, 127, 127)]  # RGB, one per car


class TopDown:
    """Draws the cars of a :class:`neural_rmp.gym.slots.CarSlots` on their map."""

    def __init__(self, floorplan: Floorplan, vehicle: Vehicle, max_side: int = 480) -> None:
        self.plan = floorplan
        self.vehicle = vehicle
        grey = (255 * floorplan_image(floorplan)[::-1]).astype(np.uint8)  # row 0 at the top
        h, w = grey.shape
        self.scale = max_side / max(h, w)  # pixels per cell
        size = (max(round(w * self.scale), 1), max(round(h * self.scale), 1))
        base = cv2.resize(grey, size, interpolation=cv2.INTER_NEAREST)
        self.base = np.repeat(base[..., None], 3, axis=-1)

    def pixels(self, xy: np.ndarray) -> np.ndarray:
        """World points (..., 2) m → integer pixel coordinates (..., 2) (x right, y down)."""
        cells = self.plan.world_to_cell(np.asarray(xy, dtype=float))  # (row, col), row 0 low
        rows = self.plan.shape[0] - 1 - cells[..., 0]
        return np.stack(((cells[..., 1] + 0.5) * self.scale, (rows + 0.5) * self.scale),
                        -1).round().astype(np.int32)

    def draw(self, slots, obs: Observation | None) -> np.ndarray:
        """(H, W, 3) uint8 RGB of the current step."""
        image = self.base.copy()
        state = slots.state
        for i, episode in enumerate(slots.episodes):
            if episode is None:
                continue
            colour = COLOURS[i % len(COLOURS)]
            path = self.pixels(np.asarray(episode.path))
            cv2.polylines(image, [path.reshape(-1, 1, 2)], False, colour, 1, cv2.LINE_AA)
            cv2.circle(image, tuple(int(v) for v in self.pixels(episode.goal)), 5, colour, -1)
            pose = state.select(np.array([i]))
            if obs is not None:
                ends = pose.to_world_frame(obs.obstacles[i:i + 1])[0]
                for point in self.pixels(ends):
                    cv2.circle(image, (int(point[0]), int(point[1])), 1, (220, 0, 0), -1)
            outline = pose.to_world_frame(self.vehicle.points[None])[0]
            cv2.polylines(image, [self.pixels(outline).reshape(-1, 1, 2)], True, colour, 2,
                          cv2.LINE_AA)
        return image

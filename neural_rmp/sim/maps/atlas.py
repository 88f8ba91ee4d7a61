"""A top-down atlas of spaces: one panel per space with its grid, doors and key statistics."""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from neural_rmp.sim.maps.floorplan import FREE, OCCUPIED, Floorplan


def floorplan_image(plan: Floorplan) -> np.ndarray:
    """Grey levels: free white, occupied black, unknown grey; row 0 at the bottom."""
    return np.where(plan.grid == FREE, 1.0, np.where(plan.grid == OCCUPIED, 0.0, 0.75))


def draw_floorplan(ax: plt.Axes, plan: Floorplan) -> None:
    x0, x1, y0, y1 = plan.extent
    ax.imshow(floorplan_image(plan), origin="lower", extent=(x0, x1, y0, y1), cmap="gray",
              vmin=0.0, vmax=1.0, interpolation="nearest")
    ax.set_aspect("equal")


def atlas_figure(spaces: Sequence, stats: Sequence[dict], columns: int = 5) -> plt.Figure:
    rows = int(np.ceil(len(spaces) / columns))
    fig, axes = plt.subplots(rows, columns, figsize=(4.2 * columns, 3.6 * rows), squeeze=False)
    for ax in axes.flat:
        ax.axis("off")
    for ax, space, row in zip(axes.flat, spaces, stats, strict=False):
        ax.axis("on")
        draw_floorplan(ax, space.floorplan)
        if space.layout is not None:
            for door in space.layout.doors:
                ax.plot(door.x, door.y, "o", color="tab:red", ms=2.5)
        narrow = row.get("narrowest_passage_m")
        detail = (f"{row.get('rooms')} rooms, {row.get('doors')} doors, narrowest {narrow} m"
                  if space.layout is not None
                  else f"{space.floorplan.resolution:g} m/cell, {space.floorplan.shape[1]} × "
                       f"{space.floorplan.shape[0]} cells")
        ax.set_title(f"{space.name} ({space.split}, {space.style})\n"
                     f"{row['free_area_m2']} m², {detail}", fontsize=8)
        ax.tick_params(labelsize=6)
    fig.tight_layout()
    return fig

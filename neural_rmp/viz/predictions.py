"""Pictures of a head's predictions against the expert's labels (TensorBoard, reports), drawn
as the head's ``figure`` says: ``point_rmps``: a top-down robot-frame view with the expert's
RMPs (red) and the predicted ones (blue); ``ranges``: the true and predicted ranges as points;
``bars``: one pair of bars per loss component. The camera frame is above each.
"""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from neural_rmp.heads import HeadSpec
from neural_rmp.rmp.packed import unpack_rmp
from neural_rmp.rmp.vehicle import Vehicle


def _numpy(value) -> np.ndarray:
    return value.detach().cpu().numpy() if hasattr(value, "detach") else np.asarray(value)


def prediction_figure(spec: HeadSpec, batch: dict, predicted: np.ndarray, count: int,
                      vehicle: Vehicle | None = None, angles: np.ndarray | None = None
                      ) -> plt.Figure:
    """``count`` samples of ``batch`` (images (B, 3, H, W) uint8, the head's label under its
    name) with labels and predictions (physical units) side by side; ``angles`` (rad): a range
    head's bearings (default the 240° laser's)."""
    from neural_rmp.viz.rmp import draw_rmps, draw_scene

    if vehicle is None:
        from neural_rmp.config import compose

        vehicle = Vehicle.from_config(compose("train").vehicle)
    fig, axes = plt.subplots(2, count, figsize=(2.3 * count, 4.6), squeeze=False)
    images = _numpy(batch["image"])[:count].transpose(0, 2, 3, 1)
    labels = _numpy(batch[spec.name])[:count]
    waypoints = _numpy(batch["waypoint"])[:count]
    for k in range(count):
        axes[0, k].imshow(images[k])
        axes[0, k].axis("off")
        ax = axes[1, k]
        if spec.figure == "point_rmps":
            draw_scene(ax, vehicle.points, None, waypoints[k])
            for packed, colour in ((labels[k], "tab:red"), (predicted[k], "tab:blue")):
                accel, metric = unpack_rmp(packed)
                draw_rmps(ax, vehicle.points, accel, metric, colour)
        elif spec.figure == "ranges":
            beams = labels.shape[-1]
            theta = (np.deg2rad(-120.0 + 4.8 * np.arange(beams)) if angles is None
                     else angles)
            for ranges, colour in ((labels[k], "tab:red"), (predicted[k], "tab:blue")):
                pts = np.stack((np.minimum(ranges, 5) * np.cos(theta),
                                np.minimum(ranges, 5) * np.sin(theta)), -1)
                ax.scatter(-pts[:, 1], pts[:, 0], s=3, color=colour)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
        else:
            truth, guess = np.ravel(labels[k]), np.ravel(predicted[k])
            x = np.arange(len(spec.components))
            ax.bar(x - 0.2, [truth[c.slice].mean() for c in spec.components], 0.4,
                   color="tab:red", label="expert")
            ax.bar(x + 0.2, [guess[c.slice].mean() for c in spec.components], 0.4,
                   color="tab:blue", label="predicted")
            ax.set_xticks(x, [c.name for c in spec.components], fontsize=6)
    axes[0, 0].set_title("red: expert, blue: predicted", fontsize=8, loc="left")
    fig.tight_layout()
    return fig

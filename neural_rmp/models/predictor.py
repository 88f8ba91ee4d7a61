"""A torch network as a predictor: numpy batch in, predictions in label units out."""

from __future__ import annotations

import numpy as np
import torch

from neural_rmp.models.network import NavigationNet


class TorchPredictor:
    """Runs ``net`` (eval mode, no gradients) on a numpy batch: ``image`` (B, H, W, 3) uint8
    and the odometry inputs (robot frame: ``waypoint`` (B, 2) m, ``local_velocity`` (B, 2) m/s,
    ``yaw_rate`` (B,) rad/s, ``steering`` (B,) rad); returns float64 predictions in label
    units."""

    def __init__(self, net: NavigationNet, device: str | torch.device = "cpu") -> None:
        self.net = net.eval()
        self.head = net.head
        self.device = torch.device(device)

    def __call__(self, batch: dict[str, np.ndarray]) -> np.ndarray:
        images = batch["image"]
        tensors = {"image": torch.from_numpy(np.ascontiguousarray(images.transpose(0, 3, 1, 2))),
                   **{k: torch.from_numpy(np.asarray(batch[k], float))
                      for k in ("waypoint", "local_velocity", "yaw_rate", "steering")}}
        with torch.inference_mode():
            tensors = {k: v.to(self.device) for k, v in tensors.items()}
            return self.net.physical(self.net(tensors)).double().cpu().numpy()

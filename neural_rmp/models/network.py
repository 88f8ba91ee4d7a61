"""The navigation network (docs/reference.md, "Data, labels, networks and training", the paper's
section IV), readable top to bottom.

image (B, 3, H, W) uint8 ─► /255, ImageNet normalisation ─► backbone ─► linear to 512
    (V camera views side by side in the width: each view through the same backbone, the V
    feature vectors concatenated before the linear layer)
waypoint (B, 2) m, local velocity (B, 2) m/s, yaw rate (B, 1) rad/s (+ optional steering) ─►
    each normalised by its data statistics ─► its own 2-layer MLP to 256
concatenate (512 + 256 k) ─► two branches Linear-ReLU-Linear-ReLU (640, 640) ─► head outputs

Outputs are predicted in label units normalised by the training labels' mean and standard
deviation (buffers saved in the checkpoint); :meth:`NavigationNet.physical` turns them back.
"""

from __future__ import annotations

import torch
from torch import nn

from neural_rmp import heads
from neural_rmp.models.backbones import build_backbone
from neural_rmp.models.metric_forms import METRICS, cholesky_metric, exp_metric, log_metric

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
ODOMETRY = {"waypoint": 2, "local_velocity": 2, "yaw_rate": 1, "steering": 1}


def mlp(sizes: list[int], last_activation: bool = True) -> nn.Sequential:
    layers: list[nn.Module] = []
    for k in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[k], sizes[k + 1]))
        if k < len(sizes) - 2 or last_activation:
            layers.append(nn.ReLU(inplace=True))
    return nn.Sequential(*layers)


class NavigationNet(nn.Module):
    """One network of the paper's comparison. head: a registered head's name
    (:mod:`neural_rmp.heads`: rmp, rmp_obstacle, depth, depth_all, controls, or your own);
    points: control points P; beams: the head's ranges (the laser's, and a head with rear
    beams continues them through the blind sector); metric: raw | cholesky | log (heads with
    per-point RMPs, see :mod:`neural_rmp.models.metric_forms`); views: camera views side by
    side in the image's width, one backbone shared over them. rmp_form and depth_sector: the
    older spellings of two heads (``head=rmp rmp_form=obstacle`` is ``rmp_obstacle``,
    ``head=depth depth_sector=all`` is ``depth_all``)."""

    def __init__(self, head: str = "rmp", backbone: str = "small_cnn", points: int = 12,
                 beams: int = 50, metric: str = "raw", inputs: tuple[str, ...] = (
                     "waypoint", "local_velocity", "yaw_rate"), image_features: int = 512,
                 encoder: int = 256, hidden: int = 640, weights: str | None = None,
                 widths: tuple[int, ...] = (32, 64, 128, 256, 512),
                 rmp_form: str | None = None, views: int = 1,
                 depth_sector: str | None = None) -> None:
        super().__init__()
        if metric not in METRICS:
            raise ValueError(f"metric must be one of {', '.join(METRICS)}; got {metric!r}")
        self.spec = heads.resolve(head, rmp_form, depth_sector)
        unknown = set(inputs) - set(ODOMETRY)
        if unknown:
            raise ValueError(f"unknown network inputs {sorted(unknown)}; choose from "
                             f"{', '.join(ODOMETRY)}")
        self.head, self.metric, self.inputs = self.spec.name, metric, tuple(inputs)
        self.points, self.beams = points, beams
        if int(views) < 1:
            raise ValueError(f"views must be at least 1; got {views!r}")
        self.views = int(views)
        self.label_shape = tuple(self.spec.label_shape(points, beams))
        self.backbone, features = build_backbone(backbone, weights, tuple(widths))
        features *= self.views
        self.project = (nn.Identity() if features == image_features
                        else nn.Linear(features, image_features))
        self.encoders = nn.ModuleDict({name: mlp([ODOMETRY[name], encoder, encoder])
                                       for name in self.inputs})
        joint = image_features + encoder * len(self.inputs)
        sizes = self.spec.branch_sizes(points, beams)
        self.branches = nn.ModuleList(
            [nn.Sequential(mlp([joint, hidden, hidden]), nn.Linear(hidden, n)) for n in sizes])
        self.register_buffer("image_mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1))
        self.register_buffer("image_std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1))
        for name in self.inputs:
            self.register_buffer(f"{name}_mean", torch.zeros(ODOMETRY[name]))
            self.register_buffer(f"{name}_std", torch.ones(ODOMETRY[name]))
        self.register_buffer("label_mean", torch.zeros(self.label_shape))
        self.register_buffer("label_std", torch.ones(self.label_shape))
        self.register_buffer("stats_ready", torch.tensor(False))

    def set_statistics(self, inputs: dict[str, torch.Tensor], labels: torch.Tensor) -> None:
        """Normalisation from a sample of training data: inputs (N, d) per name, labels (N, …)."""
        for name in self.inputs:
            x = inputs[name].reshape(len(labels), -1).double()
            getattr(self, f"{name}_mean").copy_(x.mean(0))
            getattr(self, f"{name}_std").copy_(x.std(0).clamp_min(1e-3))
        targets = self.encode(labels.double())
        self.label_mean.copy_(targets.mean(0))
        self.label_std.copy_(targets.std(0).clamp_min(1e-6))
        self.stats_ready.fill_(True)

    def features(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        image = batch["image"].float().div_(255.0)
        image = (image - self.image_mean) / self.image_std
        parts = [self.project(self.image_features(image))]
        for name in self.inputs:
            x = batch[name].float().reshape(image.shape[0], -1)  # shape[0]: batch stays dynamic
            mean, std = getattr(self, f"{name}_mean"), getattr(self, f"{name}_std")
            parts.append(self.encoders[name]((x - mean) / std))
        return torch.cat(parts, dim=-1)

    def image_features(self, image: torch.Tensor) -> torch.Tensor:
        """Backbone features (B, V · F) of normalised images (B, 3, H, V · W): each view's F
        features, in the views' order."""
        if self.views == 1:
            return self.backbone(image)
        _, channels, height, width = image.shape
        if width % self.views:
            raise ValueError(f"image width {width} does not split into {self.views} views")
        per_view = image.reshape(-1, channels, height, self.views, width // self.views)
        per_view = per_view.permute(0, 3, 1, 2, 4).reshape(-1, channels, height,
                                                          width // self.views)
        features = self.backbone(per_view)
        return features.reshape(-1, self.views * features.shape[-1])

    def forward(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        """Normalised predictions (B, *label_shape)."""
        joint = self.features(batch)
        a, b = (branch(joint) for branch in self.branches)
        n = joint.shape[0]
        if not self.spec.point_rmps:
            return torch.cat((a, b), -1).reshape(n, *self.label_shape)
        accel = a.reshape(n, self.points, 2)
        metric = b.reshape(n, self.points, 3)
        if self.metric == "cholesky":  # PSD in physical units, then normalised like the labels
            physical = cholesky_metric(metric)
            metric = (physical - self.label_mean[:, 2:]) / self.label_std[:, 2:]
        return torch.cat((accel, metric), -1)

    @property
    def label_key(self) -> str:
        """The batch's label this network regresses: its head's name."""
        return self.spec.name

    def encode(self, labels: torch.Tensor) -> torch.Tensor:
        """Labels in the units the network regresses: as they are, except the rmp head's
        metrics in log-form under ``metric=log``."""
        if not self.spec.point_rmps or self.metric != "log":
            return labels
        return torch.cat((labels[..., :2], log_metric(labels[..., 2:])), -1)

    def decode(self, targets: torch.Tensor) -> torch.Tensor:
        """Inverse of :meth:`encode`: label units."""
        if not self.spec.point_rmps or self.metric != "log":
            return targets
        return torch.cat((targets[..., :2], exp_metric(targets[..., 2:])), -1)

    def normalise(self, labels: torch.Tensor) -> torch.Tensor:
        """Labels (B, …) in label units → the normalised targets of the loss."""
        return (self.encode(labels) - self.label_mean) / self.label_std

    def physical(self, normalised: torch.Tensor) -> torch.Tensor:
        """Predictions in label units (per-point RMPs: accelerations m/s², metric numbers)."""
        return self.decode(normalised * self.label_std + self.label_mean)

"""Image backbones: torchvision ResNet-50 (the paper) and ResNet-18, and a small CNN at the
authors' 64 × 64 scale. Each maps a normalised image batch (B, 3, H, W) to (B, features).

Pretrained weights come only from a local file (``weights: PATH``, a torchvision state dict);
nothing is downloaded. The default trains from scratch.
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

BACKBONES = ("resnet50", "resnet18", "small_cnn")


class SmallCNN(nn.Module):
    """Five stride-2 3 × 3 conv + BatchNorm + ReLU stages (widths ``widths``), global average
    pooled: 64² → 2² before pooling."""

    def __init__(self, widths: tuple[int, ...] = (32, 64, 128, 256, 512)) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        channels = 3
        for width in widths:
            layers += [nn.Conv2d(channels, width, 3, stride=2, padding=1, bias=False),
                       nn.BatchNorm2d(width), nn.ReLU(inplace=True)]
            channels = width
        self.features = nn.Sequential(*layers)
        self.out_features = channels

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.features(x).mean(dim=(2, 3))


def build_backbone(name: str, weights: str | None = None,
                   widths: tuple[int, ...] = (32, 64, 128, 256, 512)) -> tuple[nn.Module, int]:
    """(module, feature count) for backbone ``name``; ``weights`` a local state-dict file."""
    if name == "small_cnn":
        net: nn.Module = SmallCNN(tuple(widths))
        features = net.out_features
    elif name in ("resnet50", "resnet18"):
        import torchvision

        net = getattr(torchvision.models, name)(weights=None)
        features = net.fc.in_features
        net.fc = nn.Identity()
    else:
        raise ValueError(f"backbone must be one of {', '.join(BACKBONES)}; got {name!r}")
    if weights:
        path = Path(weights)
        if not path.is_file():
            raise FileNotFoundError(f"backbone weights file {path} does not exist")
        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as exc:
            raise ValueError(f"{path}: not a readable torch state dict ({exc})") from None
        state = {k: v for k, v in state.items() if not k.startswith("fc.")}
        missing, unexpected = net.load_state_dict(state, strict=False)
        if missing or unexpected:
            raise ValueError(f"{path}: weights do not fit {name} (missing {missing[:3]}, "
                             f"unexpected {unexpected[:3]})")
    return net, features

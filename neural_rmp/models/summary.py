"""Parameters and FLOPs per network configuration: ``python -m neural_rmp.models.summary``.

FLOPs are counted by torch's FlopCounterMode for one forward pass at batch 1 (a multiply-add
counts as 2 FLOPs), on the configured image size.
"""

from __future__ import annotations

import argparse
import sys

import torch
from torch.utils.flop_counter import FlopCounterMode

from neural_rmp import heads as head_registry
from neural_rmp.models.network import NavigationNet

CONFIGURATIONS = (("small_cnn", 64), ("small_cnn", 128), ("resnet18", 64), ("resnet18", 224),
                  ("resnet50", 224))


def count(net: NavigationNet, size: int) -> tuple[int, int, int]:
    """(all parameters, head parameters, forward FLOPs at batch 1)."""
    batch = {"image": torch.zeros(1, 3, size, size, dtype=torch.uint8),
             "waypoint": torch.zeros(1, 2), "local_velocity": torch.zeros(1, 2),
             "yaw_rate": torch.zeros(1), "steering": torch.zeros(1)}
    net.eval()
    with torch.no_grad(), FlopCounterMode(display=False) as counter:
        net(batch)
    params = sum(p.numel() for p in net.parameters())
    head = sum(p.numel() for p in net.branches.parameters())
    return params, head, int(counter.get_total_flops())


def table(heads=head_registry.ALWAYS_LABELLED, configurations=CONFIGURATIONS) -> list[dict]:
    """One row per configuration and head (by default the paper's three)."""
    rows = []
    for backbone, size in configurations:
        for head in heads:
            params, head_params, flops = count(NavigationNet(head, backbone), size)
            rows.append({"backbone": backbone, "image": size, "head": head,
                         "parameters": params, "head_parameters": head_params,
                         "gflops": round(flops / 1e9, 4)})
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", help="also write the rows as JSON here")
    args = parser.parse_args(argv)
    rows = table()
    print(f"{'backbone':<10} {'image':>5} {'head':<9} {'parameters':>11} {'head params':>11} "
          f"{'GFLOPs':>8}")
    for r in rows:
        print(f"{r['backbone']:<10} {r['image']:>5} {r['head']:<9} {r['parameters']:>11,} "
              f"{r['head_parameters']:>11,} {r['gflops']:>8.3f}")
    if args.json:
        from neural_rmp.io import write_json

        write_json(args.json, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())

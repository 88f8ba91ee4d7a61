"""The training network's closed-loop work (DAgger rounds, the driving check) spread over
processes: each worker rebuilds the network from the run config and a weights-only snapshot of
its state, and runs the work of one space with ``usable cores // jobs`` torch threads.

A network on an accelerator, or one job, stays in the training process.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, TypeVar

import torch
from joblib import Parallel, delayed
from omegaconf import DictConfig

from neural_rmp.models.build import build_net
from neural_rmp.models.network import NavigationNet
from neural_rmp.threads import usable_cores

Item = TypeVar("Item")
# s the worker processes stay alive between calls: longer than an epoch, so each epoch's DAgger
# round and driving check reuse the workers (and their imports and compiled code) of the last
WORKERS_KEPT_S = 1800


def _rebuilt(cfg: DictConfig, weights: str, threads: int) -> NavigationNet:
    torch.set_num_threads(threads)
    net = build_net(cfg)
    net.load_state_dict(torch.load(weights, map_location="cpu", weights_only=True))
    return net.eval()


def _run(function: Callable[[Any, NavigationNet], Any], item: Any, cfg: DictConfig,
         weights: str, threads: int) -> Any:
    return function(item, _rebuilt(cfg, weights, threads))


def map_with_network(function: Callable[[Item, NavigationNet], Any], items: Sequence[Item],
                     net: NavigationNet, cfg: DictConfig, n_jobs: int) -> list[Any]:
    """``function(item, network)`` for each item, results in item order: in this process with
    ``net`` itself (one job or item, or ``net`` not on the CPU), else over ``n_jobs`` processes
    with copies of ``net`` rebuilt from ``cfg`` (its ``model``, ``vehicle``, ``data.camera``,
    ``laser``, ``expert``). ``function`` must be a module-level function (it is pickled)."""
    jobs = min(int(n_jobs), len(items))
    if jobs <= 1 or next(net.parameters()).device.type != "cpu":
        return [function(item, net) for item in items]
    threads = max(1, usable_cores() // jobs)
    with tempfile.TemporaryDirectory(prefix="neural_rmp_net_") as scratch:
        weights = str(Path(scratch) / "state.pt")
        state = {k: v.detach().contiguous() for k, v in net.state_dict().items()}
        torch.save(state, weights)
        return list(Parallel(n_jobs=jobs, idle_worker_timeout=WORKERS_KEPT_S)(
            delayed(_run)(function, item, cfg, weights, threads) for item in items))

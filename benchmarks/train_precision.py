"""Training and inference speed of the cpu profile's network under bf16 autocast,
``channels_last`` and ``torch.compile``, each against fp32, with the loss each reaches.

    python benchmarks/train_precision.py [--quick] [--json PATH]

The cpu rmp network (small CNN, 64², batch 64), 2 threads, Adam at 3e-4, synthetic batches.
Per mode: training samples/s (median of alternating rounds, as in benchmarks/train.py),
inference samples/s at batch 64 and ms at batch 1, and the mean loss of the last 20 of 200
steps over a fixed set of 16 batches from one initialisation ("equal loss": within a few per
cent of fp32's). A mode that fails (e.g. ``torch.compile`` without a working compiler) is a
row with its error.
"""

from __future__ import annotations

import contextlib
import statistics
import time

import common
import torch

from neural_rmp.models.network import NavigationNet

MODES = ("fp32", "bf16", "channels_last", "channels_last+bf16", "compile", "compile+bf16",
         "channels_last+compile")


def batches(count: int, b: int = 64, size: int = 64) -> list[dict[str, torch.Tensor]]:
    g = torch.Generator().manual_seed(1)
    return [{"image": torch.randint(0, 255, (b, 3, size, size), dtype=torch.uint8, generator=g),
             "waypoint": torch.randn(b, 2, generator=g),
             "local_velocity": torch.randn(b, 2, generator=g),
             "yaw_rate": torch.randn(b, generator=g),
             "rmp": torch.randn(b, 12, 5, generator=g)} for _ in range(count)]


def build(mode: str):
    """(network, callable network, autocast context factory) for a mode."""
    torch.manual_seed(0)
    net = NavigationNet("rmp", "small_cnn")
    if "channels_last" in mode:
        net = net.to(memory_format=torch.channels_last)
    run = torch.compile(net) if "compile" in mode else net
    if "bf16" in mode:
        def cast():
            return torch.autocast("cpu", dtype=torch.bfloat16)
    else:
        cast = contextlib.nullcontext
    return net, run, cast


def image_for(mode: str, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    if "channels_last" not in mode:
        return batch
    return {**batch, "image": batch["image"].contiguous(memory_format=torch.channels_last)}


def measure(mode: str, rounds: int, steps: int) -> dict:
    net, run, cast = build(mode)
    data = [image_for(mode, b) for b in batches(16)]
    optimiser = torch.optim.Adam(net.parameters(), 3e-4)

    def step(batch) -> float:
        with cast():
            loss = (run(batch).float() - batch["rmp"]).square().sum(dim=(1, 2)).mean()
        optimiser.zero_grad()
        loss.backward()
        optimiser.step()
        return float(loss.detach())

    started = time.perf_counter()
    step(data[0])  # compiles, for torch.compile
    first_step_s = time.perf_counter() - started
    losses = [step(data[k % len(data)]) for k in range(200)]
    rates = []
    for _ in range(rounds):
        start = time.perf_counter()
        for k in range(steps):
            step(data[k % len(data)])
        rates.append(steps * 64 / (time.perf_counter() - start))
    net.eval()
    with torch.inference_mode(), cast():
        run(data[0])
        start = time.perf_counter()
        for k in range(steps):
            run(data[k % len(data)])
        infer = steps * 64 / (time.perf_counter() - start)
        one = image_for(mode, {k: v[:1] for k, v in batches(1)[0].items()})
        run(one)
        start = time.perf_counter()
        for _ in range(50):
            run(one)
        latency = 1e3 * (time.perf_counter() - start) / 50
    return {"mode": mode, "train_samples_per_s": statistics.median(rates),
            "infer_samples_per_s": infer, "infer_batch1_ms": latency,
            "first_step_s": first_step_s, "final_loss": statistics.mean(losses[-20:])}


def main() -> None:
    args = common.parser(__doc__.splitlines()[0]).parse_args()
    torch.set_num_threads(2)
    rounds, steps = (3, 5) if args.quick else (7, 20)
    measured, rows = [], []
    for mode in MODES:
        try:
            r = measure(mode, rounds, steps)
        except Exception as exc:  # a mode this machine cannot run is a row, not a crash
            measured.append({"mode": mode, "error": f"{type(exc).__name__}: {exc}"[:300]})
            rows.append([mode, "—", "—", "—", "—", "—", f"fails: {type(exc).__name__}"])
            continue
        measured.append(r)
    base = next((r for r in measured if r["mode"] == "fp32" and "error" not in r), None)
    for r in measured:
        if "error" in r or base is None:
            continue
        rows.append([r["mode"], f"{r['train_samples_per_s']:,.0f}",
                     f"{r['train_samples_per_s'] / base['train_samples_per_s']:.2f}×",
                     f"{r['infer_samples_per_s']:,.0f}", f"{r['infer_batch1_ms']:.2f}",
                     f"{r['final_loss']:.3f}", f"{r['final_loss'] / base['final_loss'] - 1:+.1%}"])
    print("cpu rmp network (small CNN 64², batch 64, 2 threads): training and inference")
    common.print_table(["mode", "train samples/s", "vs fp32", "infer samples/s",
                        "batch-1 ms", "loss (last 20 of 200)", "vs fp32"], rows)
    common.write_json(args.json, {"command": common.command_line(), "env": common.environment(),
                                  "rows": measured})


if __name__ == "__main__":
    main()

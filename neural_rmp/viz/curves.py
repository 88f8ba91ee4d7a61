"""Loss curves of training runs, read from their TensorBoard logs, as one picture.

    python -m neural_rmp.viz.curves --out docs/figures/loss.png LABEL=RUN [LABEL=RUN ...]

RUN is a ``train.py`` run directory (``runs/NAME/TIME``, with its ``tensorboard/``). Panels:
the validation loss per epoch, the training loss per epoch (both on a log scale), and the
closed-loop reached share of the training-time driving check per epoch. A run without logs or
without a curve is one clear error naming the run.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from neural_rmp.io import save_figure

PANELS = (("val/loss", "validation loss (normalised L2)"),
          ("train/loss_epoch", "training loss per epoch"),
          ("closed_loop/reached_pct", "training-time driving check: reached %"))


class CurveError(ValueError):
    """A run whose logs cannot be read or lack a curve; the message names the run."""


def read_scalars(run: str | Path) -> dict[str, np.ndarray]:
    """Every scalar of a run's TensorBoard logs: tag → values (N,) in step order."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    logs = Path(run) / "tensorboard"
    if not logs.is_dir() or not any(logs.glob("events.out.tfevents.*")):
        raise CurveError(f"{run}: no TensorBoard logs (tensorboard/events.out.tfevents.*); "
                         "is it a train.py run directory?")
    accumulator = EventAccumulator(str(logs), size_guidance={"scalars": 0})
    accumulator.Reload()
    out = {}
    for tag in accumulator.Tags()["scalars"]:
        events = sorted(accumulator.Scalars(tag), key=lambda e: e.step)
        out[tag] = np.array([e.value for e in events], dtype=float)
    return out


def epoch_curves(run: str | Path, tags: tuple[str, ...] = tuple(t for t, _ in PANELS)
                 ) -> dict[str, np.ndarray]:
    """Per-epoch curves of ``tags`` (value k: after epoch k); a missing tag is an error."""
    scalars = read_scalars(run)
    missing = [t for t in tags if t not in scalars]
    if missing:
        raise CurveError(f"{run}: its logs have no {', '.join(missing)} curve")
    return {t: scalars[t] for t in tags}


def curves_figure(runs: dict[str, str | Path]):
    """One panel per entry of PANELS, a line per run (matplotlib Figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    curves = {label: epoch_curves(run) for label, run in runs.items()}
    fig, axes = plt.subplots(1, len(PANELS), figsize=(5 * len(PANELS), 3.8))
    for ax, (tag, title) in zip(axes, PANELS, strict=True):
        for label, per_tag in curves.items():
            values = per_tag[tag]
            ax.plot(np.arange(1, len(values) + 1), values, marker="o", label=label)
        ax.set_title(title, fontsize=10)
        if "loss" in tag:  # heads differ in scale by orders of magnitude
            ax.set_yscale("log")
        ax.set_xlabel("epoch")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return fig


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", required=True, help="PNG to write")
    parser.add_argument("runs", nargs="+", metavar="LABEL=RUN")
    args = parser.parse_args(argv)
    runs = {}
    for item in args.runs:
        label, sep, run = item.partition("=")
        if not sep or not label or not run:
            parser.error(f"expected LABEL=RUN, got {item!r}")
        runs[label] = run
    try:
        path = save_figure(curves_figure(runs), args.out)
    except CurveError as exc:
        print(f"error: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    print(f"curves: {path}")


if __name__ == "__main__":
    main()

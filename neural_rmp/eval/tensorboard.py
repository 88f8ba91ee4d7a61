"""An evaluation logged into the TensorBoard of the training run its checkpoint came from
(``evaluate.py ... log_to_run=true``): per space and mean reached / collision / stuck /
timeout % and SPL as ``evaluate/LABEL/...`` scalars at the checkpoint's global step, and the
Table-1 markdown as text."""

from __future__ import annotations

from pathlib import Path

from neural_rmp.config import ConfigError
from neural_rmp.models.checkpoint import read_checkpoint

RATES = ("reached", "collision", "stuck", "timeout")


def run_tensorboard_dir(ckpt: str | Path) -> Path:
    """RUN/tensorboard of a checkpoint at RUN/checkpoints/NAME.ckpt (train.py's layout)."""
    ckpt = Path(ckpt).resolve()
    board = ckpt.parent.parent / "tensorboard"
    if ckpt.suffix != ".ckpt" or ckpt.parent.name != "checkpoints" or not board.is_dir():
        raise ConfigError(f"config key log_to_run: {ckpt} is not a checkpoint inside a "
                          "train.py run directory (RUN/checkpoints/*.ckpt next to "
                          "RUN/tensorboard)")
    return board


def evaluation_scalars(metrics: dict, label: str) -> dict[str, float]:
    """``evaluate/LABEL/SPACE/RATE_pct``, ``.../spl`` and ``evaluate/LABEL/mean/...``."""
    out = {}
    for name, s in {**metrics["spaces"], "mean": metrics["mean"]}.items():
        for rate in RATES:
            if rate in s:
                out[f"evaluate/{label}/{name}/{rate}_pct"] = 100.0 * float(s[rate])
        if "spl" in s:
            out[f"evaluate/{label}/{name}/spl"] = float(s["spl"])
    return out


def log_evaluation(ckpt: str | Path, metrics: dict, table: str, label: str) -> Path:
    """Write one evaluation into its run's TensorBoard; returns that directory."""
    board = run_tensorboard_dir(ckpt)
    step = int(read_checkpoint(ckpt).get("global_step", 0))
    from torch.utils.tensorboard import SummaryWriter

    writer = SummaryWriter(str(board))
    try:
        for tag, value in evaluation_scalars(metrics, label).items():
            writer.add_scalar(tag, value, step)
        writer.add_text(f"evaluate/{label}/table", table, step)
    finally:
        writer.close()
    return board

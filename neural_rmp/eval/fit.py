"""How well a trained head fits its labels: ``python -m neural_rmp.eval.fit CKPT [--json F]``.

On the validation frames of the checkpoint's own training data (the expert's round 0, the
episodes the DataModule holds out: ``data.loader.val_fraction``, ``data.seed``), without
augmentation, the coefficient of determination R² = 1 − Σ(y − ŷ)² / Σ(y − ȳ)² in label units,
per output component, summarised as the head says (:meth:`neural_rmp.heads.HeadSpec.fit_summary`:
the RMP heads' accelerations ẍ, ÿ m/s² and metric numbers m11, m12, m22 over every control
point; a range head's mean over its beams; controls: v̇, ψ̇).
Metric forms (raw, cholesky, log) are compared on the same footing: label units.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from neural_rmp.config import one_line
from neural_rmp.data.datamodule import validation_mask
from neural_rmp.data.dataset import ShardDataset
from neural_rmp.data.shards import ShardError
from neural_rmp.models.checkpoint import CheckpointError, load_network
from neural_rmp.models.predictor import TorchPredictor
from neural_rmp.rmp import Expert


def r_squared(labels: np.ndarray, predicted: np.ndarray) -> np.ndarray:
    """R² per output (the trailing axes), over the frames (axis 0); NaN where a label is
    constant."""
    residual = ((labels - predicted) ** 2).sum(0)
    spread = ((labels - labels.mean(0)) ** 2).sum(0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(spread > 0, 1.0 - residual / spread, np.nan)


def fit_report(ckpt: str | Path, frames: int = 4096, seed: int = 0, batch: int = 256) -> dict:
    """R² of the checkpoint's head on (at most ``frames``) validation frames."""
    loaded = load_network(ckpt)
    cfg, net = loaded.cfg, loaded.net
    spec = net.spec
    dataset = ShardDataset(str(cfg.data.dir), Expert.from_config(cfg), rounds=[0],
                           labels=(spec.name,),
                           rear_beams=int(cfg.expert.rear_beams) if spec.rear_beams else 0)
    held = np.flatnonzero(validation_mask(dataset, float(cfg.data.loader.val_fraction),
                                          int(cfg.data.seed)))
    if held.size == 0:
        raise ShardError(f"{cfg.data.dir}: no validation frames (data.loader.val_fraction)")
    rng = np.random.default_rng(seed)
    picked = np.sort(rng.choice(held, min(frames, held.size), replace=False))
    predictor = TorchPredictor(net)
    labels, predictions = [], []
    for start in range(0, picked.size, batch):
        b = dataset.batch(picked[start:start + batch], augment=False)
        b["image"] = b["images"]
        predictions.append(predictor(b))
        labels.append(b[net.label_key])
    r2 = r_squared(np.concatenate(labels), np.concatenate(predictions))
    report = {"checkpoint": str(Path(ckpt).resolve()), "head": spec.name,
              "metric": net.metric, "frames": int(picked.size),
              "r2": spec.fit_summary(r2, int(cfg.laser.beams))}
    return report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoints", nargs="+", type=Path)
    parser.add_argument("--frames", type=int, default=4096)
    parser.add_argument("--json", type=Path, help="also write the reports here")
    args = parser.parse_args(argv)
    try:
        reports = [fit_report(c, args.frames) for c in args.checkpoints]
    except (CheckpointError, ShardError) as exc:
        print(f"error: {one_line(exc)}", file=sys.stderr)
        return 2
    for r in reports:
        cells = "  ".join(f"{k} {v:.3f}" for k, v in r["r2"].items())
        print(f"{r['checkpoint']}  ({r['head']}, metric {r['metric']}, "
              f"{r['frames']} frames)  R²: {cells}")
    if args.json:
        from neural_rmp.io import write_json

        write_json(args.json, reports)
    return 0


if __name__ == "__main__":
    sys.exit(main())

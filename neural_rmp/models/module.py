"""The LightningModule: L2 loss on normalised labels, Adam + StepLR (the authors' conventions,
docs/reference.md, "Data, labels, networks and training"), per-component losses and pictures in
TensorBoard.

The loss is the squared error summed over a sample's outputs (each weighted by its head's loss
component, 1 for the built-in heads: the paper's plain sum) and averaged over the batch, on
labels normalised by the training statistics stored in the network's buffers. With
``channels_last`` the network's weights and the training images are held in the channels-last
memory layout while fitting (the same numbers, a faster convolution on this CPU:
benchmarks/train_precision.py). With ``compile`` the training and validation forward passes run
through ``torch.compile`` of the network; the checkpoint holds the plain network's weights, and
DAgger, the driving check and export use the plain network. ``precision`` (fp32 | bf16 |
auto) is read by the training run, which sets the trainer's precision from it
(:mod:`neural_rmp.training.precision`). A non-finite loss stops the run
with an error naming the epoch and step (the last good checkpoint stays).
"""

from __future__ import annotations

import lightning as L
import torch

from neural_rmp.models.network import NavigationNet

SCHEDULES = ("step", "onecycle", "cosine")


class NonFiniteLossError(FloatingPointError):
    """The loss became NaN or infinite."""


class NavigationModule(L.LightningModule):
    def __init__(self, net: NavigationNet, lr: float = 3e-4, weight_decay: float = 0.0,
                 step_size: int = 1, gamma: float = 0.7, log_images_every: int = 1,
                 image_samples: int = 6, channels_last: bool = False,
                 compile: bool = False, precision: str = "fp32", schedule: str = "step",
                 warmup: float = 0.3) -> None:
        """``schedule``: ``step`` (StepLR: ``lr`` times ``gamma`` every ``step_size`` epochs),
        ``onecycle`` (per step, up from lr/25 to the peak ``lr`` over the first ``warmup``
        share of all steps, then cosine down to lr/10⁴) or ``cosine`` (per step, from ``lr``
        down to lr/10³ by the last step)."""
        if schedule not in SCHEDULES:
            raise ValueError(f"model.module.schedule must be one of {', '.join(SCHEDULES)}, "
                             f"got {schedule!r}")
        if not 0.0 < warmup < 1.0:
            raise ValueError(f"model.module.warmup must lie in (0, 1), got {warmup!r}")
        super().__init__()
        self.net = net
        self.save_hyperparameters(ignore=["net"], logger=False)  # train() logs the whole config
        self.run_config: dict | None = None  # train() sets the resolved run config

    def on_save_checkpoint(self, checkpoint: dict) -> None:
        """The run's config goes into the checkpoint, so it alone rebuilds the network."""
        if self.run_config is not None:
            from neural_rmp.models.checkpoint import CONFIG_KEY

            checkpoint[CONFIG_KEY] = self.run_config

    @property
    def head(self) -> str:
        return self.net.head

    def setup(self, stage: str) -> None:
        datamodule = getattr(self.trainer, "datamodule", None)
        if stage == "fit" and not bool(self.net.stats_ready) and datamodule is not None:
            batch = datamodule.statistics_batch()
            self.net.set_statistics(batch, batch[self.net.label_key])

    def on_fit_start(self) -> None:
        if self.hparams.channels_last:
            self.net.to(memory_format=torch.channels_last)
        if self.hparams.compile:  # outside the module tree: no second copy of the state dict
            self.__dict__["compiled_net"] = torch.compile(self.net)

    def forward(self, batch: dict[str, torch.Tensor]) -> torch.Tensor:
        return self.net(batch)

    def losses(self, batch: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        if self.hparams.channels_last:
            batch = {**batch, "image": batch["image"].contiguous(
                memory_format=torch.channels_last)}
        fitting_net = self.__dict__.get("compiled_net", self.net)
        error = (fitting_net(batch) - self.net.normalise(batch[self.net.label_key].float())) ** 2
        error = error.reshape(len(error), -1, error.shape[-1]) if error.ndim > 2 else \
            error.reshape(len(error), 1, -1)
        parts = {c.name: error[..., c.slice].sum(dim=(1, 2)).mean()
                 for c in self.net.spec.components}
        weights = self._loss_weights(error.shape[-1])
        if weights is not None:
            error = error * weights.to(dtype=error.dtype, device=error.device)
        parts["loss"] = error.sum(dim=(1, 2)).mean()
        return parts

    def _loss_weights(self, width: int) -> torch.Tensor | None:
        """The head's per-entry loss weights (width,), made once; None when every weight is 1
        (the paper's plain sum)."""
        cached = self.__dict__.get("_weights")
        if cached is None or cached[0] != width:
            weights = self.net.spec.component_weights(width)
            cached = (width, None if (weights == 1.0).all() else torch.as_tensor(weights))
            self.__dict__["_weights"] = cached
        return cached[1]

    def training_step(self, batch, batch_idx: int) -> torch.Tensor:
        parts = self.losses(batch)
        if not torch.isfinite(parts["loss"]):
            raise NonFiniteLossError(
                f"non-finite training loss ({parts['loss'].item()}) at epoch "
                f"{self.current_epoch}, step {self.global_step}: stopping; the last good "
                "checkpoint is kept (lower model.lr or check the data)")
        self.log_dict({f"train/{k}": v for k, v in parts.items()}, prog_bar=False,
                      on_step=True, on_epoch=True, batch_size=len(batch["image"]))
        return parts["loss"]

    def validation_step(self, batch, batch_idx: int) -> None:
        parts = self.losses(batch)
        self.log_dict({f"val/{k}": v for k, v in parts.items()}, prog_bar=True,
                      on_epoch=True, batch_size=len(batch["image"]), sync_dist=True)
        if batch_idx == 0 and self.current_epoch % self.hparams.log_images_every == 0:
            self._log_pictures(batch)

    def _log_pictures(self, batch) -> None:
        logger = self.logger
        if logger is None or not hasattr(logger.experiment, "add_figure") or \
                not self.trainer.is_global_zero:
            return
        from neural_rmp.viz.predictions import prediction_figure

        k = min(self.hparams.image_samples, len(batch["image"]))
        with torch.no_grad():
            predicted = self.net.physical(self.net({n: v[:k] for n, v in batch.items()}))
        figure = prediction_figure(self.net.spec, batch, predicted.cpu().numpy(), k)
        logger.experiment.add_figure(f"val/{self.head}_predictions", figure,
                                     global_step=self.global_step)

    def configure_optimizers(self):
        optimizer = torch.optim.Adam(self.parameters(), lr=self.hparams.lr,
                                     weight_decay=self.hparams.weight_decay)
        kind = self.hparams.get("schedule", "step")
        if kind == "step":
            scheduler = torch.optim.lr_scheduler.StepLR(optimizer, self.hparams.step_size,
                                                        self.hparams.gamma)
            return {"optimizer": optimizer, "lr_scheduler": {"scheduler": scheduler,
                                                             "interval": "epoch"}}
        total = max(int(self.trainer.estimated_stepping_batches), 1)
        lr = float(self.hparams.lr)
        if kind == "onecycle":
            scheduler = torch.optim.lr_scheduler.OneCycleLR(
                optimizer, max_lr=lr, total_steps=total,
                pct_start=float(self.hparams.get("warmup", 0.3)), div_factor=25.0,
                final_div_factor=1e4)
        else:
            scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(optimizer, T_max=total,
                                                                   eta_min=lr * 1e-3)
        return {"optimizer": optimizer, "lr_scheduler": {"scheduler": scheduler,
                                                         "interval": "step"}}

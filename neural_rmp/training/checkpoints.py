"""Checkpoints of every epoch beside ``best.ckpt`` and ``last.ckpt``
(``callbacks.epoch_checkpoints``)."""

from __future__ import annotations

from lightning.pytorch.callbacks import ModelCheckpoint


class EpochCheckpoint(ModelCheckpoint):
    """A :class:`ModelCheckpoint` that keeps ``epoch_E.ckpt`` every ``every_n_epochs`` epochs
    (``every_n_epochs=0``: none). Its state key names its file pattern, so it can sit beside the
    unmonitored ``last.ckpt`` callback, whose other settings it shares."""

    @property
    def state_key(self) -> str:
        return self._generate_state_key(monitor=self.monitor, mode=self.mode,
                                        every_n_train_steps=self._every_n_train_steps,
                                        every_n_epochs=self._every_n_epochs,
                                        train_time_interval=self._train_time_interval,
                                        filename=self.filename)

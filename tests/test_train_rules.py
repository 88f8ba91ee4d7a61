"""Training rules: the learning-rate schedules' shapes, and DAgger kept out of the
reporting spaces."""

from __future__ import annotations

import lightning as L
import numpy as np
import pytest

from neural_rmp.config import ConfigError
from neural_rmp.training.run import train
from tests.test_train import smoke_cfg


class StepRates(L.Callback):
    """The optimiser's learning rate at every training step."""

    def __init__(self) -> None:
        self.rates: list[float] = []

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx) -> None:
        self.rates.append(trainer.optimizers[0].param_groups[0]["lr"])


@pytest.mark.parametrize("schedule", ["step", "onecycle", "cosine"])
def test_learning_rate_schedules_follow_their_shapes(tmp_path, base_data, schedule):
    rates = StepRates()
    train(smoke_cfg(tmp_path, base_data, f"model.module.schedule={schedule}",
                    "model.module.lr=1e-3", "model.module.warmup=0.25",
                    "trainer.limit_train_batches=8", "trainer.max_epochs=2",
                    "dagger.enabled=false", name=schedule), extra_callbacks=[rates])
    lr = np.array(rates.rates)
    assert len(lr) == 16
    if schedule == "step":  # constant within an epoch, times gamma at the next
        np.testing.assert_allclose(lr, [1e-3] * 8 + [0.7e-3] * 8)
    elif schedule == "onecycle":  # up from lr/25 to the peak at a quarter, then down
        assert lr[0] == pytest.approx(1e-3 / 25)
        assert int(np.argmax(lr)) in (3, 4) and lr.max() == pytest.approx(1e-3, rel=0.05)
        assert (np.diff(lr[:4]) > 0).all() and (np.diff(lr[4:]) < 0).all()
        assert lr[-1] < 0.05e-3
    else:  # from lr falling every step, toward lr/1000 at the end
        assert lr[0] == pytest.approx(1e-3) and (np.diff(lr) < 0).all()
        assert lr[-1] < 0.02e-3
    with pytest.raises(Exception, match="schedule must be one of step, onecycle, cosine"):
        train(smoke_cfg(tmp_path, base_data, "model.module.schedule=linear", name="bad"))


@pytest.mark.parametrize("spaces", ["holdout", "drawn", "[home_01,slam_office_h1_05]"])
def test_dagger_in_a_reporting_space_is_refused_before_training(tmp_path, spaces):
    (tmp_path / "no_data").mkdir()
    cfg = smoke_cfg(tmp_path, tmp_path / "no_data", "dagger.enabled=true",
                    f"dagger.spaces={spaces}", name="held")
    with pytest.raises(ConfigError, match=r"dagger\.spaces: .* are for reporting only"):
        train(cfg)
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").rglob("*.ckpt"))

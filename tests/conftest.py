"""Shared fixtures: composed configs and experts for the two vehicles."""

from __future__ import annotations

import numpy as np
import pytest

from neural_rmp.config import compose
from neural_rmp.rmp import Expert


def make_expert(*overrides: str) -> Expert:
    """An expert from the project's own config with Hydra overrides."""
    return Expert.from_config(compose("main", list(overrides)))


@pytest.fixture(scope="session")
def reference_expert() -> Expert:
    return make_expert("expert=reference", "vehicle=minirccar")


@pytest.fixture(scope="session")
def exact_expert() -> Expert:
    return make_expert("expert=reference", "expert.jacobian=exact")


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(12345)

"""Every numeric config key is range-checked at load: the rule table covers every key of the
shipped configs, bad values are one ConfigError naming the key and its file, and a fuzz of
command-line overrides either builds the entry point's objects or gives that one error."""

from __future__ import annotations

import fnmatch
import math
import subprocess
import sys
from pathlib import Path

import pytest
from hydra.errors import HydraException
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from neural_rmp.config import ConfigError, compose, config_dir
from neural_rmp.ranges import RULES, check_ranges, numeric_leaves, rule_for

ROOT = Path(__file__).resolve().parents[1]


EVALUATE_GROUPS = ("agent", "vehicle", "expert", "planner", "rollout", "laser", "map_conditioning")
TRAIN_GROUPS = ("data", "model", "dagger", "trainer", "callbacks", "logger", "debug")


def shipped_configs():
    """(entry, overrides) for every entry point and every option of every config group (but
    hparams_search, which needs a sweep), each group through an entry point that uses it."""
    combos = [("main", []), ("evaluate", []), ("evaluate", ["agent=rmp"]), ("generate", []),
              ("export", []),
              ("spaces", []), ("evaluate", ["vehicle=rccar", "expert=reference",
                                            "planner=reference"]),
              ("evaluate", ["+expert.extra_rmps.slow={_target_:neural_rmp.rmp.leaves."
                            "SpeedLimitRMP,points:[0,1,11],max_speed:0.5}"])]
    for experiment in sorted(p.stem for p in (config_dir() / "experiment").glob("*.yaml")):
        for model in ("rmp", "depth", "controls"):
            combos.append(("train", [f"experiment={experiment}", f"model={model}"]))
    for entry, groups in (("evaluate", EVALUATE_GROUPS), ("train", TRAIN_GROUPS)):
        for group in groups:
            for option in sorted(p.stem for p in (config_dir() / group).glob("*.yaml")):
                combos.append((entry, [f"{group}={option}"]))
    return combos


@pytest.fixture(scope="module")
def composed():
    return [(entry, overrides, compose(entry, overrides)) for entry, overrides in
            shipped_configs()]


def test_every_numeric_key_has_a_rule_and_every_rule_a_key(composed):
    missing, used = set(), set()
    for _, _, cfg in composed:
        for key, _ in numeric_leaves(cfg):
            pattern, _ = rule_for(key)
            if pattern is None:
                missing.add(key)
            used.add(pattern)
    assert not missing, f"numeric config keys without a range rule: {sorted(missing)}"
    unused = [p for p, _ in RULES if p not in used]
    assert not unused, f"rules that match no shipped key: {unused}"


def test_the_shipped_configs_are_in_range(composed):
    for entry, _, cfg in composed:
        check_ranges(cfg, entry)


@pytest.mark.parametrize("entry, override, message", [
    ("evaluate", "episodes=0", "config key episodes must be an integer >= 1, got 0 (in "
     "{conf}/evaluate.yaml"),
    ("evaluate", "episodes=-3", "got -3"),
    ("evaluate", "episodes=2.5", "config key episodes must be an integer"),
    ("evaluate", "episodes=many", "got 'many'"),
    ("evaluate", "episodes=null", "got null"),
    ("evaluate", "rollout.dt=-0.1", "rollout.dt must be a number > 0, got -0.1 (in "
     "{conf}/rollout/default.yaml"),
    ("evaluate", "expert.goal_damping=-0.22999999999999998", "got -0.23 (in "
     "{conf}/expert/building.yaml"),
    ("evaluate", "expert.brake_guard=-1", "expert.brake_guard must be a number > 0 or null"),
    ("evaluate", "laser.dropout=1.5", "laser.dropout must be a number >= 0 and <= 1"),
    ("evaluate", "vehicle.steering_limit=2", "{conf}/vehicle/minirccar.yaml"),
    ("evaluate", "start_clearance=0", "start_clearance must be a number > 0 or null"),
    ("evaluate", "seed=nan", "config key seed must be an integer >= 0, got nan"),
    ("train", "data.augment.brightness=[0.2,-0.2]", "low <= high, got [0.2, -0.2]"),
    ("train", "data.augment.image_probability=1.5", "{conf}/data/cpu.yaml"),
    ("train", "model.module.lr=0", "model.module.lr must be a number > 0, got 0"),
    ("train", "model.net.widths=[8,0,32,64,128]", "got 0"),
    ("train", "data.loader.val_fraction=1", "must be a number >= 0 and < 1, got 1"),
    ("train", "trainer.max_epochs=0", "trainer.max_epochs"),
    ("generate", "data.episodes_per_space=0", "data.episodes_per_space"),
    ("export", "parity.frames=-1", "parity.frames"),
    ("main", "evaluation.episodes=0", "{conf}/main.yaml"),
])
def test_a_value_out_of_range_is_one_error_naming_key_and_file(entry, override, message):
    cfg = compose(entry, [override])
    with pytest.raises(ConfigError) as info:
        check_ranges(cfg, entry)
    text = str(info.value)
    assert message.format(conf=config_dir()) in text and "\n" not in text


def test_keys_whose_range_depends_on_another_key_are_checked_by_their_consumer():
    """Found by the fuzz: an obstacle-metric offset of 79 m overflowed e^(decay · offset)."""
    from neural_rmp.rmp import Expert

    with pytest.raises(ConfigError, match=r"overflows\), got 79 × 9 \(in .*default.yaml"):
        Expert.from_config(compose("evaluate", ["expert=default",
                                                "expert.obstacle_metric_offset=79"]))


def test_evaluate_with_no_episodes_exits_2_with_one_line(tmp_path):
    for value in ("0", "-3"):
        done = subprocess.run([sys.executable, str(ROOT / "evaluate.py"), f"episodes={value}",
                               f"hydra.run.dir={tmp_path / value}"], capture_output=True,
                              text=True, cwd=tmp_path, timeout=120)
        lines = [ln for ln in done.stderr.splitlines() if not ln.startswith("pybullet build")]
        assert done.returncode == 2, done.stderr
        assert lines == [f"error: config key episodes must be an integer >= 1, got {value} "
                         f"(in {config_dir()}/evaluate.yaml or its overrides)"]
        assert not list((tmp_path / value).glob("*.json")) and not list(
            (tmp_path / value).glob("*.md"))


def _numeric_keys(entry, overrides):
    return sorted({k for k, v in numeric_leaves(compose(entry, overrides))
                   if not isinstance(v, list)})


EVALUATE_KEYS = _numeric_keys("evaluate", [])
TRAIN_KEYS = [k for k in _numeric_keys("train", ["experiment=smoke"])
              if not fnmatch.fnmatch(k, "vehicle.control_points*")]
VALUES = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=True, allow_infinity=True),
                   st.sampled_from(["null", "abc", "1e400", "-0.0", "0.5", "true"]))


def _override(key: str, value) -> str:
    text = value if isinstance(value, str) else repr(value)
    return f"{key}={text}"


def _builds_evaluate(cfg) -> None:
    from neural_rmp.scene import Scene
    from neural_rmp.sim.spaces import registry

    check_ranges(cfg, "evaluate")
    Scene.from_config(cfg, registry()["home_h1"])


def _builds_train(cfg) -> None:
    from neural_rmp.data.generate import GenerationParams
    from neural_rmp.models.build import build_net
    from neural_rmp.training.dagger import check_dagger

    check_ranges(cfg, "train")
    GenerationParams.from_config(cfg.data)
    check_dagger(cfg.dagger)
    build_net(cfg)


def fuzz_override(entry: str, key: str, value) -> str:
    """Compose ``entry`` with ``key=value`` and build what its entry point builds before work;
    returns "refused by hydra" (Hydra's or OmegaConf's own error for the override), "built"
    (the value reached the key and its range rule accepts it) or "config error" (one line
    naming a key); anything else fails the test."""
    base = [] if entry == "evaluate" else ["experiment=smoke"]
    try:
        cfg = compose(entry, [*base, _override(key, value)])
    except (HydraException, OmegaConfBaseException):
        return "refused by hydra"
    build = _builds_evaluate if entry == "evaluate" else _builds_train
    try:
        build(cfg)
    except ConfigError as exc:
        assert "\n" not in str(exc) and "config" in str(exc)
        return "config error"
    stored = OmegaConf.select(cfg, key)
    pattern, rule = rule_for(key)
    assert pattern is not None or stored is None or math.isfinite(stored), (key, stored)
    assert rule is None or rule.problem(stored) is None, (key, stored)
    return "built"


FUZZ = given(entry=st.sampled_from(["evaluate", "train"]), data=st.data(), value=VALUES)


def run_fuzz(examples: int) -> list[str]:
    """The outcomes of ``examples`` derandomized fuzz draws (the same draws on every run)."""
    outcomes: list[str] = []

    @settings(max_examples=examples, deadline=None, derandomize=True, database=None,
              suppress_health_check=[HealthCheck.too_slow])
    @FUZZ
    def draw(entry, data, value):
        key = data.draw(st.sampled_from(EVALUATE_KEYS if entry == "evaluate" else TRAIN_KEYS))
        outcomes.append(fuzz_override(entry, key, value))

    draw()
    return outcomes


def test_fuzzed_numeric_overrides_build_or_give_one_config_error():
    outcomes = run_fuzz(50)
    assert "built" in outcomes and "config error" in outcomes, outcomes


@pytest.mark.slow
def test_fuzzed_numeric_overrides_many():
    outcomes = run_fuzz(1000)
    assert {"built", "config error", "refused by hydra"} <= set(outcomes), set(outcomes)

"""Where the Hydra configs live, composing them from code, config validation errors, and what a
training config's network predicts."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from omegaconf import DictConfig

_PACKAGE_DIR = Path(__file__).resolve().parent
# evaluate.py overrides that make agent=expert the expert that labels the training data (its own
# default, conf/agent/expert.yaml, is the building expert with planned manoeuvres)
LABELLING_EXPERT = ("expert=default", "rollout.recovery=none")


def config_dir() -> Path:
    """The directory holding the Hydra config groups.

    A wheel carries the configs inside the package (``neural_rmp/conf``); a source checkout or
    an editable install uses the top-level ``conf/`` next to the package.
    """
    packaged = _PACKAGE_DIR / "conf"
    if packaged.is_dir():
        return packaged
    return _PACKAGE_DIR.parent / "conf"


def human(value: Any) -> str:
    """A value as a person writes it: numbers to 10 significant digits (0.23, not
    0.22999999999999998), integers as integers, anything else as its repr."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return repr(value)
    return str(value) if isinstance(value, int) else f"{value:.10g}"


def one_line(error: BaseException | str) -> str:
    """An error message on one line (line breaks and runs of spaces become one space)."""
    return " ".join(str(error).split())


class ConfigError(ValueError):
    """A config value is missing or invalid; the message names the key and the file."""


def _hydra_runtime() -> Any | None:
    """This Hydra app's ``hydra.runtime`` node (None outside a running Hydra app)."""
    try:
        from hydra.core.hydra_config import HydraConfig

        return HydraConfig.get().runtime if HydraConfig.initialized() else None
    except (ImportError, ValueError, AttributeError):
        return None


def search_path() -> list[Path]:
    """The directories configs are read from: this run's Hydra search path (``--config-dir``
    included) when a Hydra app is running, else the package's config directory."""
    runtime = _hydra_runtime()
    sources = runtime.config_sources if runtime is not None else []
    return [config_dir(), *(Path(s.path) for s in sources if s.schema == "file")]


def chosen_option(group: str) -> str | None:
    """The option of config group ``group`` this Hydra run chose (None outside a Hydra app)."""
    runtime = _hydra_runtime()
    choice = runtime.choices.get(group) if runtime is not None else None
    return None if choice is None else str(choice)


def group_file(group: str, name: str) -> str:
    """Path of the YAML that defines option ``name`` of config group ``group`` (for messages)."""
    for directory in search_path():
        path = directory / group / f"{name}.yaml"
        if path.is_file():
            return str(path)
    return f"{group}={name} (no file {config_dir() / group / f'{name}.yaml'})"


def compose(config_name: str = "main", overrides: Sequence[str] = ()) -> DictConfig:
    """Compose a config from code (tests, notebooks) exactly as the command line would."""
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return hydra_compose(config_name=config_name, overrides=list(overrides))


class Checker:
    """Reads and validates keys of one config node; errors name ``prefix.key`` and the file.
    ``added``: keys introduced after configs were first saved (in checkpoints and exported
    models), each with the value that keeps the behaviour from before it; a node without such a
    key reads that value, any other missing key is an error."""

    def __init__(self, node: Mapping[str, Any], prefix: str, origin: str,
                 added: Mapping[str, Any] | None = None) -> None:
        self.node = node
        self.prefix = prefix
        self.origin = origin
        self.added = dict(added or {})

    def fail(self, key: str, why: str) -> ConfigError:
        return ConfigError(
            f"config key {self.prefix}.{key} {why} (in {self.origin} or its overrides)")

    def get(self, key: str) -> Any:
        if key not in self.node:
            if key in self.added:
                return self.added[key]
            raise self.fail(key, "is missing")
        return self.node[key]

    def number(self, key: str, *, positive: bool = False, nonnegative: bool = False) -> float:
        value = self.get(key)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"must be a number, got {human(value)}")
        value = float(value)
        if value != value or value in (float("inf"), float("-inf")):
            raise self.fail(key, f"must be finite, got {human(value)}")
        if positive and value <= 0:
            raise self.fail(key, f"must be > 0, got {human(value)}")
        if nonnegative and value < 0:
            raise self.fail(key, f"must be >= 0, got {human(value)}")
        return value

    def optional_number(self, key: str, *, positive: bool = False) -> float | None:
        if self.get(key) is None:
            return None
        return self.number(key, positive=positive)

    def jobs(self, key: str) -> int | str:
        """A process count: ``auto`` (every usable core, resolved by ``threads.job_count``)
        or an integer >= 1."""
        value = self.get(key)
        if value == "auto":
            return "auto"
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 1 \
                or value != int(value):
            raise self.fail(key, f"must be auto or an integer >= 1, got {human(value)}")
        return int(value)

    def choice(self, key: str, options: Iterable[str]) -> str:
        value = self.get(key)
        options = tuple(options)
        if value not in options:
            raise self.fail(key, f"must be one of {', '.join(options)}; got {human(value)}")
        return str(value)

    def vector(self, key: str, length: int) -> tuple[float, ...]:
        value = self.get(key)
        try:
            items = [float(v) for v in value]
        except (TypeError, ValueError):
            raise self.fail(key, f"must be a list of {length} numbers, "
                            f"got {human(value)}") from None
        if len(items) != length:
            raise self.fail(key, f"must have {length} numbers, got {len(items)}")
        return tuple(items)

"""The registry of heads: every :class:`~neural_rmp.heads.spec.HeadSpec` by name.

``register`` adds one (a project of your own registers its heads before it builds a network,
or names them as entry points of the group ``neural_rmp.heads`` in its package metadata, so
that the installed commands find them too); ``get`` finds one by name; ``resolve`` reads a
network config's ``head`` together with the older variant keys, which map onto heads:
``head: rmp`` with ``rmp_form: obstacle`` is the ``rmp_obstacle`` head and ``head: depth``
with ``depth_sector: all`` the ``depth_all`` head.
"""

from __future__ import annotations

from collections.abc import Mapping

from neural_rmp.config import ConfigError
from neural_rmp.heads.spec import HeadSpec

_HEADS: dict[str, HeadSpec] = {}

# (head, key, value) of an older network config → the head it names
VARIANTS: dict[tuple[str, str, str], str] = {
    ("rmp", "rmp_form", "obstacle"): "rmp_obstacle",
    ("depth", "depth_sector", "all"): "depth_all",
}
ALWAYS_LABELLED = ("rmp", "depth", "controls")  # the labels every batch carries
VARIANT_VALUES = {"rmp_form": ("full", "obstacle"), "depth_sector": ("laser", "all")}


def register(spec: HeadSpec, replace: bool = False) -> HeadSpec:
    """Add ``spec`` under its name (a second head of the same name is an error unless
    ``replace``)."""
    if not isinstance(spec, HeadSpec):
        raise TypeError(f"register takes a HeadSpec, got {type(spec).__name__}")
    if spec.name in _HEADS and not replace and _HEADS[spec.name] is not spec:
        raise ValueError(f"a head named {spec.name!r} is already registered")
    _HEADS[spec.name] = spec
    return spec


def unregister(name: str) -> None:
    """Remove the head ``name`` (tests that register their own)."""
    _HEADS.pop(name, None)


def names() -> list[str]:
    """Every registered head's name, in registration order."""
    return list(_HEADS)


def agents() -> list[str]:
    """The ``agent=`` names the registered heads drive as."""
    return list(dict.fromkeys(s.agent for s in _HEADS.values()))


PLUGIN_GROUP = "neural_rmp.heads"
_plugins_loaded = False


def load_plugins() -> None:
    """Register the heads of installed packages: each entry point of :data:`PLUGIN_GROUP`
    names a HeadSpec, or a function returning one or a list of them (importing its module may
    also register heads). Installed code only: a head name read from a checkpoint or an
    exported file selects among these and never imports anything else."""
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    from importlib import metadata

    found = metadata.entry_points()
    points = (found.select(group=PLUGIN_GROUP) if hasattr(found, "select")
              else found.get(PLUGIN_GROUP, ()))
    for point in points:
        value = point.load()
        if callable(value) and not isinstance(value, HeadSpec):
            value = value()
        for spec in value if isinstance(value, (list, tuple)) else [value]:
            if isinstance(spec, HeadSpec):
                register(spec, replace=True)


def get(name: str) -> HeadSpec:
    """The head ``name`` (the installed plugins' too); ConfigError naming the registered ones
    when there is none."""
    if str(name) not in _HEADS:
        load_plugins()
    try:
        return _HEADS[str(name)]
    except KeyError:
        raise ConfigError(f"unknown head {name!r}; registered heads: "
                          f"{', '.join(_HEADS)}") from None


def resolve(head: str, rmp_form: str | None = None,
            depth_sector: str | None = None) -> HeadSpec:
    """The head a network config names: ``head`` with the older variant keys applied."""
    name = str(head)
    for key, value in (("rmp_form", rmp_form), ("depth_sector", depth_sector)):
        if value is None:
            continue
        if str(value) not in VARIANT_VALUES[key]:
            raise ConfigError(f"config key model.net.{key} must be one of "
                              f"{', '.join(VARIANT_VALUES[key])}; got {value!r}")
        name = VARIANTS.get((name, key, str(value)), name)
    return get(name)


def _net(cfg: Mapping) -> Mapping:
    return (cfg.get("model") or {}).get("net") or {}


def from_config(cfg: Mapping) -> HeadSpec:
    """The head of a training config (its ``model.net`` node)."""
    net = _net(cfg)
    if net.get("head") is None:
        raise ConfigError("config key model.net.head is missing")
    return resolve(net["head"], net.get("rmp_form"), net.get("depth_sector"))


def from_file(head: str, cfg: Mapping) -> HeadSpec:
    """The head of an exported file: the ``head`` of its metadata with the variant keys of the
    training config stored beside it (older files name the base head)."""
    net = _net(cfg)
    return resolve(head, net.get("rmp_form"), net.get("depth_sector"))

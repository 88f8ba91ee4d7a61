"""The limits on files from someone else (maps, exported models, logs, shards, YAML), checked on
their headers and declared shapes before anything is decoded or allocated. Runs on
Python >= 3.8 (the car's runtime reads exported files through it).

- A map image may hold at most ``MAX_MAP_CELLS`` cells (50 million: 350 m x 350 m at 0.05 m).
- A YAML text (a map's YAML, the config inside an exported model) may be at most
  ``MAX_YAML_BYTES`` long and may not use anchors and aliases (``&a`` / ``*a``): none of our
  files needs them, and nested aliases expand exponentially once the document is walked.
- An exported model's ``neural_rmp.*`` metadata entries may be at most
  ``MAX_METADATA_ENTRY_BYTES`` each and ``MAX_METADATA_BYTES`` together.
- An HDF5 log or shard may declare at most ``MAX_FRAMES`` frames, and its datasets together at
  most ``MAX_DECLARED_RATIO`` times the file's own size (a header that claims more than the
  file could hold, even compressed, is a lie).
"""

from __future__ import annotations

from typing import Any

MAX_MAP_CELLS = 50_000_000
MAX_YAML_BYTES = 1 << 20            # 1 MiB
MAX_METADATA_ENTRY_BYTES = 1 << 20  # 1 MiB
MAX_METADATA_BYTES = 4 << 20        # 4 MiB
MAX_FRAMES = 50_000_000
MAX_DECLARED_RATIO = 64


class InputTooLarge(ValueError):
    """A file (or a part of one) over a documented limit; the message names it."""


class UnsafeYAML(ValueError):
    """YAML that is too long or uses anchors and aliases; the message names its source."""


def _no_alias_loader():
    import yaml

    class NoAliasLoader(yaml.SafeLoader):
        """PyYAML's safe loader that refuses every alias (and so every anchor's use)."""

        def compose_node(self, parent, index):
            if self.check_event(yaml.AliasEvent):
                event = self.peek_event()
                raise UnsafeYAML(f"alias *{event.anchor} at line {event.start_mark.line + 1}: "
                                 "anchors and aliases are not accepted")
            return super().compose_node(parent, index)

    return NoAliasLoader


def load_yaml(text: str | bytes, source: str, limit: int = MAX_YAML_BYTES) -> Any:
    """The plain data of a YAML text from outside (safe tags only), refused with UnsafeYAML
    naming ``source`` when longer than ``limit`` bytes or when it uses aliases."""
    import yaml

    size = len(text.encode("utf-8") if isinstance(text, str) else text)
    if size > limit:
        raise UnsafeYAML(f"{source}: {size} bytes of YAML, more than the limit of {limit}")
    try:
        return yaml.load(text, Loader=_no_alias_loader())
    except UnsafeYAML as exc:
        raise UnsafeYAML(f"{source}: {exc}") from None


def check_map_cells(width: int, height: int, source: str) -> None:
    """InputTooLarge when a width x height image exceeds ``MAX_MAP_CELLS``."""
    cells = int(width) * int(height)
    if width <= 0 or height <= 0 or cells > MAX_MAP_CELLS:
        raise InputTooLarge(f"{source}: a {width} x {height} image ({cells:,} cells) is over "
                            f"the limit of {MAX_MAP_CELLS:,} cells of a map")


def check_declared(declared: dict[str, tuple[tuple[int, ...], int]], frames: int,
                   file_bytes: int, source: str) -> None:
    """InputTooLarge when an HDF5 file's datasets (name -> (shape, item bytes)) declare more
    than ``MAX_FRAMES`` frames or more bytes than ``MAX_DECLARED_RATIO`` times the file."""
    if frames > MAX_FRAMES:
        raise InputTooLarge(f"{source}: declares {frames:,} frames, over the limit of "
                            f"{MAX_FRAMES:,}")
    total = 0
    for shape, itemsize in declared.values():
        count = 1
        for n in shape:
            count *= int(n)
        total += count * int(itemsize)
    if total > MAX_DECLARED_RATIO * max(int(file_bytes), 1) + (1 << 20):
        raise InputTooLarge(f"{source}: its datasets declare {total:,} bytes, more than "
                            f"{MAX_DECLARED_RATIO} times the file's {file_bytes:,} bytes "
                            "(the header claims data the file cannot hold)")

"""Remove one training run's DAgger shards from a data directory.

    python -m neural_rmp.data.prune DIR --run NAME [--dry-run]

DAgger rounds (round >= 1) are written next to the expert's data under the run's name
(``dagger-NAME-SPACE_rRR_...``); every training run adds its own, and readers that take every
round (benchmarks, ``data.inspect``, export parity) read them all. This lists a run's shards and
removes them: manifest entries first (under its lock), then the files. The expert's round 0 is
never touched. ``--list`` prints the runs a directory holds and their sizes.
"""

from __future__ import annotations

import argparse
import sys
from collections import defaultdict
from pathlib import Path

from neural_rmp.config import one_line
from neural_rmp.data.shards import ShardError, ShardRecord, read_manifest, remove_from_manifest


def runs_of(directory: Path) -> dict[str, list[ShardRecord]]:
    """The DAgger shards (round >= 1) of each run ('' for shards written without a run name)."""
    runs: dict[str, list[ShardRecord]] = defaultdict(list)
    for record in read_manifest(directory).values():
        if record.round >= 1:
            runs[record.run].append(record)
    return dict(runs)


def describe(name: str, records: list[ShardRecord]) -> str:
    """One line: the run's shard count, rounds, frames and size."""
    rounds = sorted({r.round for r in records})
    frames = sum(r.frames for r in records)
    size = sum(r.bytes for r in records) / 1e9
    return (f"{name or '(no run name)'}: {len(records)} shards, rounds {rounds[0]}-{rounds[-1]}, "
            f"{frames:,} frames, {size:.2f} GB")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("directory", type=Path)
    parser.add_argument("--run", help="the run whose DAgger shards go ('' : those without a name)")
    parser.add_argument("--list", action="store_true", help="list the runs and stop")
    parser.add_argument("--dry-run", action="store_true", help="show what would go")
    args = parser.parse_args(argv)
    try:
        if not (args.directory / "manifest.json").exists():
            raise ShardError(f"{args.directory / 'manifest.json'}: no manifest (not a data "
                             "directory)")
        runs = runs_of(args.directory)
        if args.list or args.run is None:
            for name in sorted(runs):
                print(describe(name, runs[name]))
            if not runs:
                print(f"{args.directory}: no DAgger shards")
            return 0
        if args.run not in runs:
            known = ", ".join(repr(n) for n in sorted(runs)) or "none"
            raise ShardError(f"{args.directory}: no DAgger shards of run {args.run!r} "
                             f"(runs: {known})")
        records = runs[args.run]
        print(("would remove " if args.dry_run else "removing ") + describe(args.run, records))
        if not args.dry_run:
            remove_from_manifest(args.directory, [r.file for r in records])
    except ShardError as exc:
        print(f"error: {one_line(exc)}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""HDF5 shards of expert rollouts and the manifest that lists the complete ones.

One shard per (space, DAgger round, worker); its layout is documented in ``data/README.md``.
Per frame (one 0.1 s control step of one car), robot frame (x forward, y left) unless stated:

=================  ==========================  =============================================
dataset            dtype, shape                meaning
=================  ==========================  =============================================
images             uint8 (N, H, W, 3)          camera RGB, one frame per chunk
scan               float64 (N, beams)          laser ranges, m (the depth head's label)
extra_obstacles    float64 (N, K, 2)           the expert's obstacle points beyond the scan's
                                               end points (rear beams on the map, memory), m
extra_valid        bool (N, K)                 which of those are valid
waypoint           float64 (N, 2)              waypoint the expert steered to, m
path_waypoint      float64 (N, 2)              the planner's waypoint, m (differs while the
                                               expert escapes a deadlock)
speed              float64 (N,)                signed forward speed, m/s
steering           float64 (N,)                steering angle ψ, rad
yaw_rate           float64 (N,)                yaw rate ω, rad/s
local_velocity     float64 (N, 2)              velocity of the rear axle centre, m/s
pose               float64 (N, 3)              world x, y (m), θ (rad)
controls           float64 (N, 2)              the expert's command [v̇ m/s², ψ̇ rad/s]; in
                                               planned frames the plan's, which drove
planned            bool (N,)                   the car drove a planned turn-round manoeuvre
                                               (``data.turn_round``; absent in older shards:
                                               none)
episode, step      int32 (N,)                  episode id in the shard, step in the episode
=================  ==========================  =============================================

plus ``episodes/{id, start, goal, outcome, first, frames}`` per kept episode and
``laser/angles`` (beams,) rad with the mount as attribute. Everything the expert used is stored
at float64, so the labels computed at load time equal the expert's decisions bit for bit.

Shards are written under a temporary name and renamed when complete; the manifest
(``manifest.json``) is updated under a file lock and rewritten atomically, so it only ever
lists whole shards.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import time
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path

import h5py
import numpy as np

from neural_rmp.io import write_json
from neural_rmp.limits import InputTooLarge, check_declared

FORMAT_VERSION = 1
MANIFEST = "manifest.json"
FRAME_FLOAT = ("scan", "waypoint", "path_waypoint", "speed", "steering", "yaw_rate",
               "local_velocity", "pose", "controls")
FRAME_DATASETS = ("images", "extra_obstacles", "extra_valid", *FRAME_FLOAT, "episode", "step")
OPTIONAL_FRAME = ("planned",)  # per-frame datasets a shard may lack (older shards): all False
TABLE_DATASETS = ("laser/angles", "episodes/id", "episodes/first", "episodes/outcome")
SMALL_CHUNK = 256  # frames per chunk of the small per-frame datasets


class ShardError(ValueError):
    """A shard or the manifest is missing, truncated or corrupt; the message names the file."""


@dataclass(frozen=True)
class ShardRecord:
    """A manifest entry: file name (relative to the data directory), counts and checksum."""

    file: str
    space: str
    round: int
    worker: int
    workers: int
    frames: int
    episodes: int
    dropped_episodes: int
    bytes: int
    sha256: str
    run: str = ""  # the DAgger run that wrote it ("" for expert data and imported logs)


def shard_name(space: str, round_: int, worker: int, workers: int, run: str = "") -> str:
    """File name of one shard: ``SPACE_rRR_wWWofNN.h5``; a DAgger run's own rounds are
    ``dagger-RUN-SPACE_rRR_wWWofNN.h5`` (each learner aggregates its own data)."""
    def safe(text: str) -> str:
        return "".join(c if c.isalnum() or c in "-_." else "_" for c in text)

    prefix = f"dagger-{safe(run)}-" if run else ""
    return f"{prefix}{safe(space)}_r{round_:02d}_w{worker:02d}of{workers:02d}.h5"


def sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


class ShardWriter:
    """Appends kept episodes to a new shard file (call inside ``io.atomic_path``).

    image_shape (H, W, 3); beams of the scan; extra points K per frame; compression for the
    images (None, "lzf" or "gzip").
    """

    def __init__(self, path: Path, image_shape: tuple[int, int, int], beams: int, extra: int,
                 compression: str | None = None) -> None:
        self.file = h5py.File(path, "w", libver="latest")
        self.frames = 0
        self.episode_rows: list[dict] = []
        f = self.file
        f.create_dataset("images", (0, *image_shape), np.uint8, maxshape=(None, *image_shape),
                         chunks=(1, *image_shape), compression=compression)
        shapes = {"scan": (beams,), "waypoint": (2,), "path_waypoint": (2,), "speed": (),
                  "steering": (), "yaw_rate": (), "local_velocity": (2,), "pose": (3,),
                  "controls": (2,)}
        for name, shape in shapes.items():
            self._small(name, shape, np.float64)
        self._small("extra_obstacles", (extra, 2), np.float64)
        self._small("extra_valid", (extra,), np.bool_)
        self._small("episode", (), np.int32)
        self._small("step", (), np.int32)
        self._small("planned", (), np.bool_)

    def _small(self, name: str, shape: tuple[int, ...], dtype) -> None:
        # a zero-size dimension (no extra obstacle points: rear_sensing=none) gets an
        # unlimited maximum so that its chunk dimension can be 1 (HDF5 wants positive chunks)
        self.file.create_dataset(name, (0, *shape), dtype,
                                 maxshape=(None, *(d if d else None for d in shape)),
                                 chunks=(SMALL_CHUNK, *(max(d, 1) for d in shape)))

    def append_episode(self, frames: dict[str, np.ndarray], start, goal, outcome: str) -> None:
        """Append one episode's frames (arrays keyed by dataset name, T frames each)."""
        count = len(frames["images"])
        episode = len(self.episode_rows)
        frames = dict(frames, episode=np.full(count, episode, np.int32),
                      step=np.arange(count, dtype=np.int32))
        frames.setdefault("planned", np.zeros(count, np.bool_))
        for name in (*FRAME_DATASETS, *OPTIONAL_FRAME):
            ds = self.file[name]
            ds.resize(self.frames + count, axis=0)
            ds[self.frames:] = frames[name]
        self.episode_rows.append({"id": episode, "start": start, "goal": goal,
                                  "outcome": outcome, "first": self.frames, "frames": count})
        self.frames += count

    def close(self, attrs: dict, laser_angles: np.ndarray, laser_mount) -> None:
        """Write the episode table, the laser geometry and the attributes; close the file."""
        f = self.file
        rows = self.episode_rows
        group = f.create_group("episodes")
        group["id"] = np.array([r["id"] for r in rows], np.int32)
        group["start"] = np.array([r["start"] for r in rows], np.float64).reshape(-1, 3)
        group["goal"] = np.array([r["goal"] for r in rows], np.float64).reshape(-1, 2)
        group["first"] = np.array([r["first"] for r in rows], np.int64)
        group["frames"] = np.array([r["frames"] for r in rows], np.int64)
        group.create_dataset("outcome", data=np.array([r["outcome"] for r in rows], dtype="S16"))
        laser = f.create_group("laser")
        laser["angles"] = np.asarray(laser_angles, np.float64)
        laser.attrs["mount"] = np.asarray(laser_mount, np.float64)
        for key, value in attrs.items():
            f.attrs[key] = value
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["frames"] = self.frames
        f.attrs["episodes"] = len(rows)
        f.close()


def check_shard(path: Path, record: ShardRecord | None = None, verify: str = "size") -> int:
    """Open a shard and check its layout (and its size or checksum against ``record``);
    returns its frame count or raises ShardError naming the file."""
    if not path.is_file():
        raise ShardError(f"{path}: shard listed in the manifest does not exist")
    if record is not None:
        size = path.stat().st_size
        if size != record.bytes:
            raise ShardError(f"{path}: {size} bytes but the manifest says {record.bytes} "
                             "(truncated or overwritten)")
        if verify == "checksum" and sha256(path) != record.sha256:
            raise ShardError(f"{path}: checksum does not match the manifest (corrupt)")
    try:
        with h5py.File(path, "r") as f:
            if int(f.attrs.get("format_version", -1)) != FORMAT_VERSION:
                raise ShardError(f"{path}: not a neural_rmp shard of format {FORMAT_VERSION}")
            frames = int(f.attrs["frames"])
            for name in FRAME_DATASETS:
                if name not in f:
                    raise ShardError(f"{path}: dataset {name!r} is missing")
            check_declared(declared_shapes(f), frames, path.stat().st_size, str(path))
            for name in (*FRAME_DATASETS, *(n for n in OPTIONAL_FRAME if n in f)):
                if f[name].shape[0] != frames:
                    raise ShardError(f"{path}: dataset {name!r} has {f[name].shape[0]} frames, "
                                     f"the shard says {frames}")
            for name in TABLE_DATASETS:
                if name not in f:
                    raise ShardError(f"{path}: {name!r} (laser geometry or episode table) "
                                     "is missing")
    except ShardError:
        raise
    except InputTooLarge as exc:
        raise ShardError(str(exc)) from None
    except Exception as exc:  # h5py raises OSError/KeyError subclasses for corrupt files
        raise ShardError(f"{path}: cannot be read as an HDF5 shard ({exc})") from None
    if record is not None and frames != record.frames:
        raise ShardError(f"{path}: {frames} frames but the manifest says {record.frames}")
    return frames


def declared_shapes(f: h5py.File) -> dict[str, tuple[tuple[int, ...], int]]:
    """Every dataset's declared (shape, bytes per item), read from the headers alone."""
    out: dict[str, tuple[tuple[int, ...], int]] = {}

    def visit(name: str, node) -> None:
        if isinstance(node, h5py.Dataset):
            out[name] = (tuple(int(n) for n in node.shape), int(node.dtype.itemsize))

    f.visititems(visit)
    return out


@contextmanager
def _flock(path: Path, on_wait: Callable[[], None] | None = None) -> Iterator[None]:
    """Hold an exclusive ``flock`` on ``path`` (created if missing); ``on_wait()`` is called
    once when another process holds it. The kernel releases the lock of a killed process."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            if on_wait is not None:
                on_wait()
            fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _locked(directory: Path) -> AbstractContextManager[None]:
    return _flock(Path(directory) / ".manifest.lock")


def writing(directory: Path, name: str,
            on_wait: Callable[[], None] | None = None) -> AbstractContextManager[None]:
    """The writer's lock of shard ``name``: one process at a time writes it. A second writer
    waits here until the first has finished (and then finds the shard complete) or died; only
    the holder may delete a dead writer's temporary files."""
    return _flock(Path(directory) / f".{name}.lock", on_wait)


def read_manifest(directory: Path) -> dict[str, ShardRecord]:
    """The complete shards of a data directory (empty when it has no manifest yet)."""
    path = Path(directory) / MANIFEST
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text())
        return {name: ShardRecord(**entry) for name, entry in data["shards"].items()}
    except (ValueError, KeyError, TypeError) as exc:
        raise ShardError(f"{path}: malformed manifest ({exc})") from None


def _write_manifest(directory: Path, shards: dict[str, ShardRecord]) -> None:
    write_json(directory / MANIFEST, {
        "format_version": FORMAT_VERSION,
        "updated": time.strftime("%Y-%m-%dT%H:%M:%S"),
        "shards": {name: asdict(r) for name, r in sorted(shards.items())}})


def add_to_manifest(directory: Path, record: ShardRecord) -> None:
    """Add (or replace) one shard's entry, under the manifest lock, atomically."""
    directory = Path(directory)
    with _locked(directory):
        shards = read_manifest(directory)
        shards[record.file] = record
        _write_manifest(directory, shards)


def remove_from_manifest(directory: Path, names: list[str]) -> list[ShardRecord]:
    """Drop these shards' entries (under the lock, atomically), then delete their files; a
    reader never sees a listed shard whose file is gone. Returns the removed records."""
    directory = Path(directory)
    with _locked(directory):
        shards = read_manifest(directory)
        removed = [shards.pop(name) for name in names if name in shards]
        _write_manifest(directory, shards)
    for record in removed:
        (directory / record.file).unlink(missing_ok=True)
    return removed


def is_complete(directory: Path, name: str) -> bool:
    """Whether shard ``name`` is in the manifest and its file has the recorded size."""
    record = read_manifest(directory).get(name)
    path = Path(directory) / name
    return record is not None and path.is_file() and path.stat().st_size == record.bytes


def remove_stale_temporaries(directory: Path, name: str) -> list[Path]:
    """Delete temporary files a killed writer of shard ``name`` left behind (call while holding
    :func:`writing`, so that no live writer's file is taken for a dead one's)."""
    stale = sorted(Path(directory).glob(f".{name}.*.tmp"))
    for path in stale:
        path.unlink(missing_ok=True)
    return stale


def code_version() -> str:
    """Package version plus the git commit of the source tree when there is one."""
    from neural_rmp import __version__

    root = Path(__file__).resolve().parents[2]
    head = root / ".git" / "HEAD"
    try:
        ref = head.read_text().strip()
        if ref.startswith("ref: "):
            ref_path = root / ".git" / ref[5:]
            if ref_path.exists():
                ref = ref_path.read_text().strip()
            else:
                packed = (root / ".git" / "packed-refs").read_text().splitlines()
                ref = next(line.split()[0] for line in packed if line.endswith(ref[5:]))
        return f"{__version__}+g{ref[:10]}"
    except (OSError, StopIteration):
        return __version__

"""Files from someone else are data: a checkpoint crafted to run code when unpickled is refused
by every command that reads one, before anything in it runs; a map, log, shard, YAML text or
exported model whose header claims more than the limits (neural_rmp.limits) is refused from
the header, quickly and without allocating what it claims."""

from __future__ import annotations

import struct
import subprocess
import sys
import time
import tracemalloc
import zlib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch

from neural_rmp.data.logs import LogError, read_log
from neural_rmp.data.shards import FRAME_DATASETS, ShardError, check_shard
from neural_rmp.limits import UnsafeYAML, load_yaml
from neural_rmp.models.checkpoint import CheckpointError, load_network, read_checkpoint
from neural_rmp.runtime.model_file import ExportError, read_metadata
from neural_rmp.sim.maps.floorplan import FloorplanError
from neural_rmp.sim.maps.rosmap import read_ros_map

ROOT = Path(__file__).resolve().parents[1]


class CreatesAFile:
    """Unpickling this calls ``open(target, "w")``: the file appears if the loader runs code."""

    def __init__(self, target: Path) -> None:
        self.target = str(target)

    def __reduce__(self):
        return (open, (self.target, "w"))


def malicious_checkpoint(path: Path, target: Path, good: Path | None = None) -> Path:
    """A checkpoint whose pickle would create ``target``: a real one (``good``) with the
    payload added, or a bare Lightning-shaped dict."""
    checkpoint = (torch.load(good, weights_only=True) if good is not None
                  else {"state_dict": {}, "epoch": 0, "global_step": 0})
    checkpoint["state_dict"]["payload"] = CreatesAFile(target)
    torch.save(checkpoint, path)
    return path


def test_todays_checkpoint_loads_in_safe_mode(checkpoints):
    for head in ("rmp", "depth", "controls"):
        data = torch.load(checkpoints[head], map_location="cpu", weights_only=True)
        assert "state_dict" in data and "neural_rmp_config" in data
        assert load_network(checkpoints[head]).net.head == head


def test_a_checkpoint_that_would_run_code_is_refused_in_process(tmp_path, checkpoints):
    target = tmp_path / "created_by_the_pickle"
    evil = malicious_checkpoint(tmp_path / "evil.ckpt", target, checkpoints["rmp"])
    with pytest.raises(CheckpointError, match=r"evil\.ckpt: refused: it asks to load the "
                                              r"global (builtins|io)\.open"):
        load_network(evil)
    with pytest.raises(CheckpointError, match="refused"):
        read_checkpoint(evil)
    assert not target.exists()


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=240)


def test_every_command_exits_2_on_a_malicious_checkpoint_and_nothing_runs(tmp_path):
    target = tmp_path / "created_by_the_pickle"
    evil = malicious_checkpoint(tmp_path / "evil.ckpt", target)
    out = tmp_path / "out"
    commands = {
        "evaluate": ["evaluate.py", "agent=rmp", f"ckpt={evil}", "episodes=1",
                     f"hydra.run.dir={out / 'evaluate'}"],
        "export": ["export_tensorrt.py", f"ckpt={evil}", f"out={out / 'm.onnx'}",
                   f"hydra.run.dir={out / 'export'}"],
        "init_from": ["train.py", "experiment=smoke", f"init_from={evil}",
                      f"paths.runs_dir={out / 'runs'}", f"data.dir={out / 'data'}"],
        "resume": ["train.py", "experiment=smoke", f"ckpt_path={evil}",
                   f"paths.runs_dir={out / 'runs'}", f"data.dir={out / 'data'}"],
    }
    with ThreadPoolExecutor(2) as pool:
        done = dict(zip(commands, pool.map(lambda c: run(*c), commands.values()), strict=True))
    for name, proc in done.items():
        assert proc.returncode == 2, f"{name}: {proc.returncode} {proc.stderr[-800:]}"
        errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
        assert len(errors) == 1 and "evil.ckpt: refused" in errors[0], (name, proc.stderr)
        assert "Traceback" not in proc.stderr, name
    assert not target.exists()
    assert not (out / "data").exists()  # refused before any data was generated


def refused_quickly(call, error, match: str, claimed_bytes: int) -> None:
    """``call()`` raises ``error`` matching ``match`` in well under a second, with its peak
    traced memory far below what the input claims."""
    tracemalloc.start()
    start = time.perf_counter()
    try:
        with pytest.raises(error, match=match):
            call()
        elapsed = time.perf_counter() - start
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert elapsed < 0.5, elapsed
    assert peak < min(claimed_bytes / 20, 64 << 20), peak


def png_header(width: int, height: int) -> bytes:
    """A PNG whose header claims width x height grey pixels (its data is a few bytes)."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        return (struct.pack(">I", len(data)) + kind + data
                + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height,
                                                               8, 0, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"\x00" * 64)) + chunk(b"IEND", b""))


MAP_YAML = ("image: {image}\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\n"
            "occupied_thresh: 0.65\nfree_thresh: 0.196\n")


@pytest.mark.parametrize("side", [60_000, 8_000])
def test_a_map_image_whose_header_claims_too_many_cells_is_refused(tmp_path, side):
    (tmp_path / "huge.png").write_bytes(png_header(side, side))
    (tmp_path / "huge.yaml").write_text(MAP_YAML.format(image="huge.png"))
    refused_quickly(lambda: read_ros_map(tmp_path / "huge.yaml"), FloorplanError,
                    r"huge\.png.*over the limit of 50,000,000 cells", side * side)


def test_yaml_with_aliases_is_refused_before_it_expands(tmp_path):
    levels = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    levels += [f"a{k}: &a{k} [{', '.join([f'*a{k - 1}'] * 10)}]" for k in range(1, 9)]
    text = "\n".join(levels) + "\n"  # 10^9 leaves once walked
    refused_quickly(lambda: load_yaml(text, "laughs.yaml"), UnsafeYAML,
                    r"laughs\.yaml: alias \*a0 at line 2", 10**9)
    (tmp_path / "m.pgm").write_bytes(b"P5\n2 2\n255\n\x00\x00\x00\x00")
    (tmp_path / "laughs.yaml").write_text(MAP_YAML.format(image="m.pgm") + text)
    with pytest.raises(FloorplanError, match="anchors and aliases are not accepted"):
        read_ros_map(tmp_path / "laughs.yaml")
    with pytest.raises(UnsafeYAML, match="more than the limit"):
        load_yaml("k: " + "v" * (2 << 20), "long.yaml")
    assert load_yaml("a: [1, 2]\nb: {c: x}\n", "plain.yaml") == {"a": [1, 2], "b": {"c": "x"}}


def lying_h5(path: Path, frames: int, image_frames: int | None = None) -> Path:
    """An HDF5 file whose datasets declare ``frames`` frames (chunked, nothing written)."""
    image_frames = frames if image_frames is None else image_frames
    with h5py.File(path, "w") as f:
        f.create_dataset("images", (image_frames, 64, 64, 3), np.uint8, chunks=(1, 64, 64, 3))
        for name, shape in {"scan": (50,), "speed": (), "steering": (), "yaw_rate": (),
                            "waypoint": (2,)}.items():
            f.create_dataset(name, (frames, *shape), np.float64,
                             chunks=(min(1024, frames), *shape))
        f.create_dataset("laser/angles", data=np.linspace(-2, 2, 50))
        f.attrs["dt"] = 0.1
    return path


def test_a_log_claiming_billions_of_frames_or_mismatched_lengths_is_refused(tmp_path):
    huge = lying_h5(tmp_path / "huge.h5", 2_000_000_000)
    refused_quickly(lambda: read_log(huge), LogError, r"huge\.h5: declares 2,000,000,000 "
                                                      r"frames, over the limit", 2e9 * 12288)
    big = lying_h5(tmp_path / "big.h5", 10_000_000)  # under the frame limit, 123 GB declared
    refused_quickly(lambda: read_log(big), LogError, r"big\.h5: its datasets declare "
                                                     r"[\d,]+ bytes, more than 64 times", 1.2e11)
    odd = lying_h5(tmp_path / "odd.h5", 100, image_frames=200)
    with pytest.raises(LogError, match=r"odd\.h5: dataset scan has shape \(100, 50\); "
                                       r"expected 2 dimensions and 200 frames"):
        read_log(odd)


def test_a_shard_whose_header_claims_more_than_the_file_holds_is_refused(tmp_path):
    path = tmp_path / "lying.h5"
    with h5py.File(path, "w") as f:
        for name in FRAME_DATASETS:
            shape = (64, 64, 3) if name == "images" else ()
            f.create_dataset(name, (10_000_000, *shape), np.uint8,
                             chunks=(1, *shape) if shape else (4096,))
        f.attrs["format_version"] = 1
        f.attrs["frames"] = 10_000_000
    refused_quickly(lambda: check_shard(path), ShardError,
                    r"lying\.h5: its datasets declare [\d,]+ bytes", 1.2e11)


def onnx_with_metadata(path: Path, entries: dict[str, str]) -> Path:
    """The bytes of an ONNX ModelProto holding only ``metadata_props`` (field 14)."""
    def varint(n: int) -> bytes:
        out = bytearray()
        while True:
            out.append((n & 0x7F) | (0x80 if n > 0x7F else 0))
            n >>= 7
            if not n:
                return bytes(out)

    def field(number: int, data: bytes) -> bytes:
        return varint(number << 3 | 2) + varint(len(data)) + data

    body = b"".join(field(14, field(1, k.encode()) + field(2, v.encode()))
                    for k, v in entries.items())
    path.write_bytes(body)
    return path


GOOD_META = {"head": "rmp", "inputs": '["image", "waypoint"]', "label_shape": "[12, 5]",
             "camera": "{}", "laser_angles": "[0.0, 0.5]", "normalisation": "{}",
             "config": "vehicle: {name: minirccar}\n"}


def test_onnx_metadata_that_is_huge_or_of_the_wrong_type_is_refused(tmp_path):
    meta = {f"neural_rmp.{k}": v for k, v in GOOD_META.items()}
    assert read_metadata(onnx_with_metadata(tmp_path / "good.onnx", meta))["head"] == "rmp"
    huge = onnx_with_metadata(tmp_path / "huge.onnx", {**meta, "neural_rmp.config":
                                                       "a: " + "x" * (3 << 20)})
    refused_quickly(lambda: read_metadata(huge), ExportError,
                    r"huge\.onnx: metadata over the limit", 3 << 20)
    cases = {"inputs": ('{"image": 1}', "metadata inputs must be a JSON list"),
             "camera": ("[1, 2]", "metadata camera must be a JSON mapping"),
             "laser_angles": ('["a"]', "laser_angles must be finite numbers"),
             "config": ("a: &x [1]\nb: *x\n", "anchors and aliases are not accepted"),
             "normalisation": ("{not json", "metadata normalisation is not valid JSON")}
    for key, (value, message) in cases.items():
        bad = onnx_with_metadata(tmp_path / f"{key}.onnx", {**meta, f"neural_rmp.{key}": value})
        with pytest.raises(ExportError, match=message):
            read_metadata(bad)
    lacking = {k: v for k, v in meta.items() if k != "neural_rmp.config"}
    with pytest.raises(ExportError, match="metadata lacks config"):
        read_metadata(onnx_with_metadata(tmp_path / "lacking.onnx", lacking))

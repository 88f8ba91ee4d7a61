"""The bad-input corpus: every malformed input a user can hand an entry point — config files,
ROS maps and their images, shards and manifests, checkpoints, ONNX files, recorded logs — is
exit status 2 with one line naming the file and the problem, and leaves no file behind.

The text inputs live in ``tests/bad_inputs/`` (maps, configs for ``--config-dir``, files that are
not what their suffix says); binary ones are made here from real artefacts by truncating or
editing them. Most cases run the entry point's ``main`` in this process (fast); a sample runs
as a real subprocess to check the exit status the shell sees.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch
from omegaconf import open_dict

from neural_rmp.config import compose

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "bad_inputs"
MAPS = CORPUS / "maps"


def truncate(source: Path, target: Path) -> Path:
    data = source.read_bytes()
    target.write_bytes(data[: len(data) // 2])
    return target


@pytest.fixture(scope="module")
def made(checkpoints, tmp_path_factory) -> dict[str, Path]:
    """The corpus's binary inputs, made from real files."""
    from neural_rmp.data.generate import generate
    from neural_rmp.data.logs import write_log
    from neural_rmp.deploy.export import export
    from neural_rmp.sim.world.sensors import LaserParams

    root = tmp_path_factory.mktemp("bad_inputs")
    out: dict[str, Path] = {}
    good = root / "good_data"
    generate(compose("generate", ["data=tiny", f"data.dir={good}"]))
    shard = sorted(good.glob("home_01*.h5"))[0].name

    def data_copy(name: str) -> Path:
        target = root / name
        shutil.copytree(good, target)
        return target

    out["truncated_shard"] = data_copy("truncated_shard")
    truncate(good / shard, out["truncated_shard"] / shard)
    out["schema_shard"] = data_copy("schema_shard")
    with h5py.File(out["schema_shard"] / shard, "a") as f:
        del f["controls"]  # the file keeps its size: only the schema check can see it
    out["not_hdf5_shard"] = data_copy("not_hdf5_shard")
    size = (good / shard).stat().st_size
    (out["not_hdf5_shard"] / shard).write_bytes(b"not a shard\n".ljust(size, b"\0"))
    out["missing_shard"] = data_copy("missing_shard")
    (out["missing_shard"] / shard).unlink()
    out["bad_manifest"] = data_copy("bad_manifest")
    (out["bad_manifest"] / "manifest.json").write_text('{"shards": [not json')
    out["other_looks"] = data_copy("other_looks")
    out["shard_name"] = Path(shard)

    ckpt = Path(checkpoints["rmp"])
    out["truncated_ckpt"] = truncate(ckpt, root / "truncated.ckpt")
    torch.save({"weights": [1, 2, 3]}, root / "foreign.ckpt")
    out["foreign_ckpt"] = root / "foreign.ckpt"
    cfg = compose("export", [f"ckpt={ckpt}", f"out={root / 'good.onnx'}", "tensorrt.build=off",
                             "parity.frames=0"])
    with open_dict(cfg):
        cfg.output_dir = str(root)
    export(cfg)
    out["truncated_onnx"] = truncate(root / "good.onnx", root / "truncated.onnx")
    import onnx
    from onnx import TensorProto, helper

    graph = helper.make_graph([helper.make_node("Identity", ["x"], ["y"])], "g",
                              [helper.make_tensor_value_info("x", TensorProto.FLOAT, [1])],
                              [helper.make_tensor_value_info("y", TensorProto.FLOAT, [1])])
    onnx.save(helper.make_model(graph), root / "foreign.onnx")
    out["foreign_onnx"] = root / "foreign.onnx"

    angles = LaserParams().angles
    frames = {"images": np.zeros((6, 64, 64, 3), np.uint8), "scan": np.full((6, 50), 3.0),
              "speed": np.full(6, 0.5), "steering": np.zeros(6), "yaw_rate": np.zeros(6),
              "waypoint": np.tile([1.0, 0.0], (6, 1))}

    def log(name: str, **changes) -> Path:
        data = {**frames, **changes}
        data = {k: v for k, v in data.items() if v is not None}
        out[name] = write_log(root / f"{name}.h5", data, angles, (0.08, 0.0), 0.1)
        return out[name]

    log("log_nan_speed", speed=np.array([0.5, np.nan, 0.5, 0.5, 0.5, 0.5]))
    log("log_missing_scan", scan=None)
    log("log_wrong_beams", scan=np.full((6, 20), 3.0))
    log("log_short_steering", steering=np.zeros(4))
    log("log_float_images", images=np.zeros((6, 64, 64, 3), np.float32))
    with h5py.File(root / "log_empty.h5", "w") as f:  # chunked writing refuses no frames
        for name, values in frames.items():
            f.create_dataset(name, data=values[:0])
        f.create_dataset("laser/angles", data=angles).attrs["mount"] = (0.08, 0.0)
        f.attrs["dt"] = 0.1
    out["log_empty"] = root / "log_empty.h5"
    return out


def run_main(entry: str, args: list[str], workdir: Path) -> tuple[int, list[str]]:
    """Run an entry point's main in this process: (exit status, stderr lines without the
    pybullet banner)."""
    err = io.StringIO()
    code = 0
    argv = sys.argv
    cwd = os.getcwd()
    try:
        os.chdir(workdir)
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            if entry in ("evaluate", "export", "train", "generate"):
                module = {"evaluate": "neural_rmp.cli.evaluate",
                          "export": "neural_rmp.cli.export_tensorrt",
                          "train": "neural_rmp.cli.train",
                          "generate": "neural_rmp.data.generate"}[entry]
                main = __import__(module, fromlist=["main"]).main
                sys.argv = [entry, *args, f"hydra.run.dir={workdir / 'run'}"]
                try:
                    main()
                except SystemExit as exc:
                    code = int(exc.code or 0)
            else:
                module = {"inspect": "neural_rmp.data.inspect",
                          "logs": "neural_rmp.data.logs"}[entry]
                code = __import__(module, fromlist=["main"]).main(args)
    finally:
        sys.argv = argv
        os.chdir(cwd)
    lines = [ln for ln in err.getvalue().splitlines()
             if ln.strip() and not ln.startswith("pybullet build time")]
    return code, lines


def files_under(path: Path) -> dict[str, tuple[int, float]]:
    if not path.exists():
        return {}
    return {str(p.relative_to(path)): (p.stat().st_size, p.stat().st_mtime)
            for p in path.rglob("*") if p.is_file() and ".hydra" not in p.parts}


CFG = ["--config-dir", str(CORPUS / "configs")]
EVAL = ["spaces=[home_h1]", "episodes=1"]
# (case, entry, arguments (with {name} for made inputs), the file the message names,
#  a word of the problem)
CASES = [
    ("config: steering limit", "evaluate", [*CFG, "vehicle=steering_huge", *EVAL],
     "configs/vehicle/steering_huge.yaml", "steering_limit"),
    ("config: short control-point rows", "evaluate", [*CFG, "vehicle=short_rows", *EVAL],
     "configs/vehicle/short_rows.yaml", "6 columns"),
    ("config: no beams", "evaluate", [*CFG, "laser=no_beams", *EVAL],
     "configs/laser/no_beams.yaml", "laser.beams"),
    ("config: unknown Jacobian", "evaluate", [*CFG, "expert=sideways", *EVAL],
     "configs/expert/sideways.yaml", "jacobian"),
    ("config: zero dt", "evaluate", [*CFG, "rollout=zero_dt", *EVAL],
     "configs/rollout/zero_dt.yaml", "rollout.dt"),
    ("config: no episodes", "evaluate", ["episodes=0"], "conf/evaluate.yaml", "episodes"),
    ("config: probability above 1", "train", ["experiment=smoke",
                                              "data.augment.image_probability=1.5"],
     "conf/data/tiny.yaml", "image_probability"),
    *[(f"map: {name}", "evaluate", [f"spaces=[{MAPS / name}.yaml]", "episodes=2"],
       f"maps/{name}.yaml", word) for name, word in [
        ("missing_image", "does not exist"), ("garbage_image", "could not be decoded"),
        ("zero_resolution", "resolution"), ("text_resolution", "resolution"),
        ("wrong_resolution", "nothing drivable"), ("short_origin", "origin"),
        ("negate_two", "negate"), ("thresholds_inverted", "free_thresh"),
        ("unknown_mode", "mode"), ("missing_keys", "missing key"),
        ("not_a_mapping", "mapping"), ("invalid_yaml", "not valid YAML"),
        ("all_occupied", "nothing drivable"), ("closet", "start/goal pairs")]],
    ("map: no such file", "evaluate", [f"spaces=[{MAPS}/nowhere.yaml]", "episodes=2"],
     "maps/nowhere.yaml", "does not exist"),
    ("shard: truncated", "inspect", ["{truncated_shard}"], "{truncated_shard}/{shard_name}",
     "bytes"),
    ("shard: wrong schema", "inspect", ["{schema_shard}"], "{schema_shard}/{shard_name}",
     "controls"),
    ("shard: not HDF5", "inspect", ["{not_hdf5_shard}"], "{not_hdf5_shard}/{shard_name}",
     "HDF5"),
    ("shard: listed but missing", "inspect", ["{missing_shard}"],
     "{missing_shard}/{shard_name}", "missing"),
    ("shard: malformed manifest", "inspect", ["{bad_manifest}"],
     "{bad_manifest}/manifest.json", "malformed"),
    ("shard: malformed manifest (generation)", "generate",
     ["data=tiny", "data.dir={bad_manifest}"], "{bad_manifest}/manifest.json", "malformed"),
    ("shard: other looks", "generate", ["data=tiny", "data.dir={other_looks}", "data.looks=2"],
     "{other_looks}/{shard_name}", "data.looks"),
    ("checkpoint: not a checkpoint", "evaluate",
     ["agent=rmp", f"ckpt={CORPUS}/checkpoints/garbage.ckpt", *EVAL],
     "checkpoints/garbage.ckpt", "checkpoint"),
    ("checkpoint: truncated", "evaluate", ["agent=rmp", "ckpt={truncated_ckpt}", *EVAL],
     "{truncated_ckpt}", "checkpoint"),
    ("checkpoint: foreign", "evaluate", ["agent=rmp", "ckpt={foreign_ckpt}", *EVAL],
     "{foreign_ckpt}", "checkpoint"),
    ("checkpoint: missing", "evaluate", ["agent=rmp", f"ckpt={CORPUS}/nowhere.ckpt", *EVAL],
     "nowhere.ckpt", "does not exist"),
    ("checkpoint: truncated (export)", "export", ["ckpt={truncated_ckpt}"],
     "{truncated_ckpt}", "checkpoint"),
    ("checkpoint: foreign (export)", "export", ["ckpt={foreign_ckpt}"], "{foreign_ckpt}",
     "checkpoint"),
    ("onnx: not ONNX", "evaluate", ["agent=rmp", f"ckpt={CORPUS}/onnx/garbage.onnx", *EVAL],
     "onnx/garbage.onnx", "ONNX"),
    ("onnx: truncated", "evaluate", ["agent=rmp", "ckpt={truncated_onnx}", *EVAL],
     "{truncated_onnx}", "ONNX"),
    ("onnx: no metadata", "evaluate", ["agent=rmp", "ckpt={foreign_onnx}", *EVAL],
     "{foreign_onnx}", "metadata"),
    ("log: not HDF5", "logs", ["import", f"{CORPUS}/logs/not_hdf5.h5", "--out", "{out}"],
     "logs/not_hdf5.h5", "HDF5"),
    ("log: NaN speed", "logs", ["import", "{log_nan_speed}", "--out", "{out}"],
     "{log_nan_speed}", "NaN"),
    ("log: missing scan", "logs", ["import", "{log_missing_scan}", "--out", "{out}"],
     "{log_missing_scan}", "scan"),
    ("log: wrong beam count", "logs", ["import", "{log_wrong_beams}", "--out", "{out}"],
     "{log_wrong_beams}", "beams"),
    ("log: short steering", "logs", ["import", "{log_short_steering}", "--out", "{out}"],
     "{log_short_steering}", "steering"),
    ("log: float images", "logs", ["import", "{log_float_images}", "--out", "{out}"],
     "{log_float_images}", "uint8"),
    ("log: no frames", "logs", ["import", "{log_empty}", "--out", "{out}"], "{log_empty}",
     "no frames"),
]


@pytest.mark.parametrize("case, entry, args, names, problem", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_exit_2_with_one_line_and_no_file_left(made, tmp_path, case, entry, args,
                                                           names, problem):
    values = {**{k: str(v) for k, v in made.items()}, "out": str(tmp_path / "out")}
    args = [a.format(**values) for a in args]
    named = names.format(**values)
    inputs = [Path(a.split("=", 1)[-1]) for a in args]  # the data directories it reads
    before = {p: files_under(p) for p in [tmp_path, *(p for p in inputs if p.is_dir())]}
    code, lines = run_main(entry, args, tmp_path)
    assert code == 2, (case, lines)
    assert len(lines) == 1 and lines[0].startswith("error: "), (case, lines)
    assert named in lines[0] and problem in lines[0], (case, lines[0])
    for path, files in before.items():
        after = files_under(path)
        assert after == files, (case, sorted(set(after) - set(files)))


def test_a_sample_of_the_corpus_as_real_processes(made, tmp_path):
    """The exit status and stderr the shell sees, for one input of each kind."""
    runs = [
        ([str(ROOT / "evaluate.py"), f"spaces=[{MAPS}/all_occupied.yaml]", "episodes=2"],
         "maps/all_occupied.yaml"),
        ([str(ROOT / "evaluate.py"), "agent=rmp", f"ckpt={made['truncated_ckpt']}", *EVAL],
         str(made["truncated_ckpt"])),
        (["-m", "neural_rmp.data.logs", "import", str(made["log_nan_speed"]), "--out",
          str(tmp_path / "out")], str(made["log_nan_speed"])),
    ]
    procs = [subprocess.Popen([sys.executable, *args, *(
        [f"hydra.run.dir={tmp_path / f'run{k}'}"] if "evaluate.py" in args[0] else [])],
        cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for k, (args, _) in enumerate(runs)]
    for proc, (_, named) in zip(procs, runs, strict=True):
        _, err = proc.communicate(timeout=300)
        lines = [ln for ln in err.splitlines() if ln and not ln.startswith("pybullet build")]
        assert proc.returncode == 2 and len(lines) == 1 and named in lines[0], lines
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_corpus_manifest_is_what_the_cases_use():
    """Every file in tests/bad_inputs is used by a case (no dead corpus entries)."""
    text = json.dumps(CASES) + (CORPUS / "maps").as_posix()
    for path in CORPUS.rglob("*"):
        if path.is_file() and path.suffix in (".yaml", ".ckpt", ".onnx", ".h5"):
            assert path.stem in text, path

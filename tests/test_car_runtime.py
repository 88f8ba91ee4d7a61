"""The car's runtime without the training stack: the controller, the expert's solve and the
exported file's metadata import no torch, pybullet, Lightning, Hydra (nor OmegaConf, numba or
onnx); the same code is valid Python 3.8; and it drives an exported file from a fresh venv
holding only numpy, onnxruntime and this project's base install."""

from __future__ import annotations

import fnmatch
import json
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from neural_rmp.config import compose
from neural_rmp.rmp import Expert
from neural_rmp.runtime.model_file import ExportError, read_metadata

ROOT = Path(__file__).resolve().parents[1]
TRAINING_STACK = ("torch", "pybullet", "lightning", "hydra", "omegaconf", "numba", "onnx",
                  "cv2", "matplotlib", "h5py", "scipy", "tensorboard", "torchvision")

# Imports the controller with the training stack made unimportable; prints what it loaded.
BLOCKED_IMPORT = """
import importlib.abc, json, sys
BLOCK = set(sys.argv[1].split(","))
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] in BLOCK:
            raise ImportError("blocked: " + name)
sys.meta_path.insert(0, Block())
from neural_rmp.runtime.controller import Controller
import neural_rmp.ros2.core  # the ROS 2 node's core runs on the car too
print(json.dumps(sorted(m.__file__ for n, m in sys.modules.items()
                        if n.startswith("neural_rmp") and getattr(m, "__file__", None))))
"""

# Drives an exported file for a few steps and reports what the process had imported.
DRIVE = """
import json, sys
import numpy as np
from neural_rmp.runtime.controller import Controller, Guard
import neural_rmp.ros2.core
ctl = Controller.from_file(sys.argv[1], guard=Guard(deadline=5.0))
rng = np.random.default_rng(0)
image = rng.integers(0, 255, (ctl.camera["height"], ctl.camera["width"], 3), dtype=np.uint8)
commands = [list(ctl.step(image, 0.5, 0.05, 0.1, [1.5, 0.3])) for _ in range(3)]
reasons = [ctl.step(image, 0.5, 0.05, 0.1, [1.5, 0.3]).reason,
           ctl.step(None, 0.5, 0, 0, [1, 0]).reason]
print(json.dumps({"commands": commands, "reasons": reasons, "python": sys.version_info[:2],
                  "modules": sorted({m.split(".")[0] for m in sys.modules})}))
"""


def runtime_files() -> list[Path]:
    """The package files the controller imports, found with the training stack blocked."""
    result = subprocess.run([sys.executable, "-c", BLOCKED_IMPORT, ",".join(TRAINING_STACK)],
                            cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    return [Path(f) for f in json.loads(result.stdout)]


def test_the_controller_imports_without_the_training_stack_and_is_python_3_8():
    files = runtime_files()
    names = {f.relative_to(ROOT).as_posix() for f in files}
    assert "neural_rmp/runtime/controller.py" in names and "neural_rmp/rmp/expert.py" in names
    assert "neural_rmp/ros2/core.py" in names
    vermin = subprocess.run([str(Path(sys.executable).parent / "vermin"), "--no-tips",
                             "--violations", "-t=3.8-", *map(str, files)],
                            capture_output=True, text=True, timeout=300)
    assert vermin.returncode == 0, vermin.stdout[-3000:] + vermin.stderr[-1000:]
    # ruff holds the same files to Python 3.8 syntax: each is under a py38 pattern
    settings = tomllib.loads((ROOT / "pyproject.toml").read_text())
    patterns = [p for p, v in settings["tool"]["ruff"]["per-file-target-version"].items()
                if v == "py38"]
    uncovered = [n for n in names if not any(fnmatch.fnmatch(n, p) for p in patterns)]
    assert not uncovered, f"runtime files without a py38 ruff target: {uncovered}"


def test_the_expert_without_numba_gives_the_same_controls(tmp_path):
    """The compiled loops as plain Python (the car's install) match numba to rounding."""
    rng = np.random.default_rng(7)
    cars, beams = 3, 40
    inputs = {"steering": rng.uniform(-0.3, 0.3, cars), "yaw_rate": rng.uniform(-1, 1, cars),
              "velocity": np.stack((rng.uniform(-0.5, 1.0, cars), np.zeros(cars)), -1),
              "obstacles": rng.uniform(-3, 3, (cars, beams, 2)),
              "waypoint": rng.uniform(-2, 2, (cars, 2))}
    np.savez(tmp_path / "inputs.npz", **inputs)
    script = """
import sys, importlib.abc, json
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path, target=None):
        if name.split(".")[0] == "numba":
            raise ImportError("blocked")
sys.meta_path.insert(0, Block())
import numpy as np, yaml
from neural_rmp.compiled import HAVE_NUMBA
from neural_rmp.rmp import Expert
assert not HAVE_NUMBA
cfg = yaml.safe_load(open(sys.argv[1]))
d = np.load(sys.argv[2])
out = {}
for backend in ("fused", "numba", "numpy"):
    cfg["expert"]["backend"] = backend
    e = Expert.from_config(cfg, origin="test")
    out[backend] = e.solve(d["steering"], d["yaw_rate"], d["velocity"], d["obstacles"],
                           d["waypoint"]).controls.tolist()
print(json.dumps(out))
"""
    cfg = compose("evaluate", [])
    from omegaconf import OmegaConf

    node = OmegaConf.to_container(cfg, resolve=False)
    (tmp_path / "cfg.yaml").write_text(OmegaConf.to_yaml({"vehicle": node["vehicle"],
                                                          "expert": node["expert"]}))
    result = subprocess.run([sys.executable, "-c", script, str(tmp_path / "cfg.yaml"),
                             str(tmp_path / "inputs.npz")], cwd=ROOT, capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-2000:]
    plain = json.loads(result.stdout)
    for backend in ("fused", "numba"):
        expert = Expert.from_config(compose("evaluate", [f"expert.backend={backend}"]))
        compiled = expert.solve(inputs["steering"], inputs["yaw_rate"], inputs["velocity"],
                                inputs["obstacles"], inputs["waypoint"]).controls
        np.testing.assert_allclose(plain[backend], compiled, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(plain["numpy"], compiled, rtol=1e-9, atol=1e-12)


def test_metadata_reader_needs_no_onnx_package_and_rejects_damage(exported, tmp_path):
    import onnx

    meta = read_metadata(exported)
    expected = {p.key[len("neural_rmp."):]: p.value for p in onnx.load(str(exported)
                                                                         ).metadata_props}
    assert meta == expected and meta["head"] == "rmp"
    data = exported.read_bytes()
    for name, content in {"empty": b"", "cut": data[:len(data) // 2],
                          "text": b"not an onnx file at all\n" * 10}.items():
        bad = tmp_path / f"{name}.onnx"
        bad.write_bytes(content)
        with pytest.raises(ExportError, match=rf"{name}\.onnx: (not a valid ONNX model|an ONNX "
                                              "model without neural_rmp metadata)"):
            read_metadata(bad)


@pytest.fixture(scope="module")
def car_venv(tmp_path_factory) -> Path:
    """A fresh venv with only numpy, onnxruntime and this project's base install."""
    venv = tmp_path_factory.mktemp("car") / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    pip = subprocess.run([str(venv / "bin" / "pip"), "install", "-q", "numpy", "onnxruntime",
                          str(ROOT)], capture_output=True, text=True, timeout=900)
    assert pip.returncode == 0, pip.stderr[-3000:]
    return venv


def test_a_fresh_venv_without_training_dependencies_drives_an_exported_file(car_venv,
                                                                            exported):
    listed = subprocess.run([str(car_venv / "bin" / "pip"), "list", "--format=json"],
                            capture_output=True, text=True, timeout=120, check=True)
    installed = {p["name"].lower() for p in json.loads(listed.stdout)}
    assert not installed & {"torch", "pybullet", "lightning", "hydra-core", "omegaconf",
                            "numba", "onnx"}
    result = subprocess.run([str(car_venv / "bin" / "python"), "-c", DRIVE, str(exported)],
                            cwd=car_venv.parent, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    report = json.loads(result.stdout)
    assert not set(report["modules"]) & set(TRAINING_STACK)
    assert np.all(np.isfinite(report["commands"]))
    assert report["reasons"][0] is None and report["reasons"][1] == "input: no camera image"
    # the same commands as the full install gives for the same file and inputs
    full = subprocess.run([sys.executable, "-c", DRIVE, str(exported)], cwd=ROOT,
                          capture_output=True, text=True, timeout=300)
    assert full.returncode == 0, full.stderr[-3000:]
    np.testing.assert_allclose(report["commands"], json.loads(full.stdout)["commands"],
                               rtol=1e-6, atol=1e-9)

"""The installed console scripts: each answers --help, and the Hydra ones take the same
overrides as the scripts at the top of a checkout."""

from __future__ import annotations

import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import yaml

BIN = Path(sys.executable).parent
HYDRA = {"neural-rmp-train": "train", "neural-rmp-evaluate": "evaluate",
         "neural-rmp-export": "export", "neural-rmp-generate": "generate"}
ARGPARSE = ("neural-rmp-spaces", "neural-rmp-inspect", "neural-rmp-prune", "neural-rmp-logs",
            "neural-rmp-report")


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / args[0]), *args[1:]], capture_output=True, text=True,
                          timeout=120)


def test_every_console_script_answers_help():
    names = (*HYDRA, *ARGPARSE, "neural-rmp")
    missing = [n for n in names if not (BIN / n).is_file()]
    assert not missing, f"not installed in {BIN}: {missing}"
    with ThreadPoolExecutor(4) as pool:
        done = dict(zip(names, pool.map(lambda n: run(n, "--help"), names), strict=True))
    for name, proc in done.items():
        assert proc.returncode == 0, f"{name} --help: {proc.stderr[-500:]}"
        assert "usage" in proc.stdout.lower() or "override" in proc.stdout.lower(), name


@pytest.mark.parametrize(("command", "config"), sorted(HYDRA.items()))
def test_hydra_console_scripts_take_overrides(command, config):
    key, value = {"train": ("seed", 7), "evaluate": ("episodes", 3),
                  "export": ("parity.frames", 5), "generate": ("data.seed", 11)}[config]
    proc = run(command, "--cfg", "job", f"{key}={value}")
    assert proc.returncode == 0, proc.stderr[-500:]
    node = yaml.safe_load(proc.stdout)
    for part in key.split("."):
        node = node[part]
    assert node == value

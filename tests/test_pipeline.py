"""The main job as the whole pipeline (python -m neural_rmp): data → train → evaluate → export,
run end to end at the test suite's size."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import onnx
import pytest

from neural_rmp.config import ConfigError, compose

REPO = Path(__file__).resolve().parents[1]


def main_job(*overrides: str, timeout: int = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "neural_rmp", *overrides], cwd=REPO,
                          capture_output=True, text=True, timeout=timeout)


def small(out: Path, data: Path, *more: str) -> list[str]:
    """The pipeline at the smoke profile's size: 2 heads, 3 episodes in one holdout space."""
    return [f"hydra.run.dir={out}", f"train_overrides=['experiment=smoke','data.dir={data}']",
            "heads=[rmp,controls]", "scenarios=[goal_behind]", "evaluation.spaces=[home_h1]",
            "evaluation.episodes=3", "evaluation.n_jobs=1", "export_overrides=['parity.frames=8']",
            *more]


@pytest.fixture(scope="module")
def pipeline_run(tmp_path_factory) -> tuple[Path, Path, subprocess.CompletedProcess]:
    root = tmp_path_factory.mktemp("pipeline")
    out, data = root / "run", root / "data"
    result = main_job(*small(out, data))
    assert result.returncode == 0, result.stderr[-3000:]
    return out, data, result


def test_main_job_runs_every_stage_into_one_run_directory(pipeline_run):
    out, data, result = pipeline_run
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["seconds"]) == ["scenarios", "data", "train", "evaluate", "export"]
    assert summary["scenarios"]["goal_behind"]["outcome"] == "reached"
    assert summary["data"]["frames"] > 0 and summary["data"]["dir"] == str(data.resolve())
    assert summary["data"]["reused"] == 0
    manifest = json.loads((data / "manifest.json").read_text())
    assert sum(s["frames"] for s in manifest["shards"].values()
               if s["round"] == 0) == summary["data"]["frames"]
    for head in ("rmp", "controls"):
        ckpt = out / "train" / head / "checkpoints" / "last.ckpt"
        assert ckpt.is_file() and summary["train"][head]["checkpoint"] == str(ckpt)
        assert list((out / "train" / head / "tensorboard").glob("events.out.tfevents.*"))
        metrics = json.loads((out / "evaluation" / head / "metrics.json").read_text())
        assert metrics["spaces"]["home_h1"]["episodes"] == 3
        assert metrics["ckpt"] == str(ckpt.resolve())
        model = onnx.load(str(out / "export" / f"{head}.onnx"))
        assert {p.key: p.value for p in model.metadata_props}["neural_rmp.head"] == head
        assert summary["export"][head]["parity_ok"] is True
        assert summary["export"][head]["prediction_max_abs"] <= 1e-4 * 10
        assert (out / "export" / f"{head}.build_engine.sh").is_file()
    expert = json.loads((out / "evaluation" / "expert" / "metrics.json").read_text())
    assert expert["agent"] == "expert" and expert["spaces"]["home_h1"]["episodes"] == 3
    # the same episodes for every agent: one start and goal per row
    starts = {a: [r["start"] for r in json.loads(
        (out / "evaluation" / a / "metrics.json").read_text())["spaces"]["home_h1"]["rows"]]
        for a in ("expert", "rmp", "controls")}
    assert starts["expert"] == starts["rmp"] == starts["controls"]
    table = (out / "report" / "table.md").read_text()
    for label in ("| expert |", "| rmp |", "| controls |"):
        assert label in table
    png = (out / "report" / "compare_home_h1.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"Table 1 (expert and heads): {out / 'report' / 'table.md'}" in result.stdout
    assert not list(out.rglob("*.tmp"))  # atomic writes leave no temporary files


def test_main_job_reuses_complete_data(pipeline_run, tmp_path):
    _, data, _ = pipeline_run
    before = {p.name: p.stat().st_mtime_ns for p in data.glob("*.h5")}
    result = main_job(*small(tmp_path / "again", data, "stages=[data]"))
    assert result.returncode == 0, result.stderr[-3000:]
    assert {p.name: p.stat().st_mtime_ns for p in data.glob("*.h5")} == before
    assert "2 expert shards (0 generated now, 2 complete already)" in result.stdout
    assert json.loads((tmp_path / "again" / "summary.json").read_text())["data"]["reused"] == 2


@pytest.mark.parametrize("override, message", [
    ("stages=[scenarios,fly]", "config key stages names unknown stage(s) ['fly']; known: "
                               "['scenarios', 'data', 'train', 'evaluate', 'export']"),
    ("heads=[rmp,steer]", "config key heads names unknown head(s) ['steer']; known: rmp, "
                          "rmp_obstacle, depth, depth_all, controls"),
    ("stages=[evaluate,export]", "config key stages: export needs the train stage (it exports "
                                 "the checkpoints this run trains)"),
])
def test_main_job_bad_stages_are_one_config_error(override, message):
    from neural_rmp.pipeline import check_stages

    with pytest.raises(ConfigError) as error:
        check_stages(compose("main", [override]))
    assert str(error.value) == message


def test_main_job_bad_stages_are_one_clear_line(tmp_path):
    """The command itself: exit status 2 and the error as its last line, no traceback."""
    result = main_job(f"hydra.run.dir={tmp_path}", "heads=[rmp,steer]", timeout=120)
    assert result.returncode == 2
    assert result.stderr.strip().splitlines()[-1] == (
        "error: config key heads names unknown head(s) ['steer']; known: rmp, rmp_obstacle, "
        "depth, depth_all, controls")
    assert "Traceback" not in result.stderr

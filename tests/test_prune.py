"""python -m neural_rmp.data.prune: one run's DAgger shards leave the manifest and the disk."""

from __future__ import annotations

from neural_rmp.config import compose
from neural_rmp.data.generate import generate
from neural_rmp.data.prune import main
from neural_rmp.data.shards import read_manifest


def test_prune_removes_one_runs_dagger_shards_only(tmp_path, capsys):
    common = ["data=tiny", "data.spaces=[home_01]", "data.episodes_per_space=2",
              f"data.dir={tmp_path}"]
    generate(compose("generate", common))
    for run in ("keep", "drop"):
        generate(compose("generate", [*common, "data.round=1", f"+data.run={run}"]))
    before = read_manifest(tmp_path)
    runs = {r.run for r in before.values() if r.round == 1}
    assert len(before) == 3 and runs == {"keep", "drop"}
    assert main([str(tmp_path), "--list"]) == 0
    assert "drop: 1 shards" in capsys.readouterr().out
    assert main([str(tmp_path), "--run", "drop", "--dry-run"]) == 0
    assert read_manifest(tmp_path) == before  # a dry run changes nothing
    assert main([str(tmp_path), "--run", "drop"]) == 0
    after = read_manifest(tmp_path)
    assert sorted(after) == sorted(n for n, r in before.items() if r.run != "drop")
    gone = [tmp_path / n for n, r in before.items() if r.run == "drop"]
    assert gone and not any(p.exists() for p in gone)
    assert all((tmp_path / n).exists() for n in after)
    assert main([str(tmp_path), "--run", "drop"]) == 2  # nothing of that run left: one line
    assert "no DAgger shards of run 'drop'" in capsys.readouterr().err
    assert main([str(tmp_path / "nowhere"), "--list"]) == 2

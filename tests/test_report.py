"""The Table-1 report builds from stored evaluation runs (metrics.json + trajectories)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from omegaconf import open_dict

from neural_rmp.config import compose
from neural_rmp.eval.closed_loop import evaluate
from neural_rmp.eval.metrics import mean_interval, wilson_interval
from neural_rmp.eval.report import ReportError, build_report, main
from neural_rmp.eval.trajectories import load_results, save_results
from neural_rmp.rollout import EpisodeResult
from neural_rmp.sim.planning.episodes import EpisodeSpec


def run(tmp_path, name: str, *overrides: str):
    cfg = compose("evaluate", ["spaces=[home_h1]", "episodes=4", "rollout.max_steps=200",
                               "plot_episodes=3", *overrides])
    with open_dict(cfg):
        cfg.output_dir = str(tmp_path / name)
    evaluate(cfg)
    return tmp_path / name


def test_report_from_stored_runs(tmp_path, capsys):
    default = run(tmp_path, "default")
    reference = run(tmp_path, "reference", "expert=reference")
    assert main([f"expert={default}", f"reference expert={reference}", "--out",
                 str(tmp_path / "report")]) == 0
    table = (tmp_path / "report" / "table.md").read_text()
    stored = json.loads((default / "metrics.json").read_text())
    cell = (f"{100 * stored['spaces']['home_h1']['reached']:.1f} / "
            f"{100 * stored['spaces']['home_h1']['collision']:.1f}")
    assert f"| expert | {cell} |" in table and "| reference expert |" in table
    assert "[" in table  # the Wilson intervals table
    assert (tmp_path / "report" / "compare_home_h1.png").read_bytes()[:4] == b"\x89PNG"
    assert (tmp_path / "report" / "outcomes.png").read_bytes()[:4] == b"\x89PNG"
    report = json.loads((tmp_path / "report" / "report.json").read_text())
    assert set(report["mean"]) == {"expert", "reference expert"}
    assert "report:" in capsys.readouterr().out
    # several runs under one label (e.g. training seeds): their mean ± std
    assert main([f"both={default},{reference}", "--out", str(tmp_path / "seeds")]) == 0
    both = json.loads((tmp_path / "seeds" / "report.json").read_text())["mean"]["both"]
    ref = json.loads((reference / "metrics.json").read_text())
    assert both["reached"] == pytest.approx((stored["mean"]["reached"] + ref["mean"]["reached"])
                                            / 2)
    assert both["runs"] == 2 and "reached_std" in both
    pooled = round(stored["mean"]["reached"] * stored["mean"]["episodes"]) + \
        round(ref["mean"]["reached"] * ref["mean"]["episodes"])
    assert both["reached_pooled_ci95"] == pytest.approx(
        list(wilson_interval(pooled, 2 * stored["mean"]["episodes"])))
    assert both["reached_runs_ci95"][0] <= both["reached"] <= both["reached_runs_ci95"][1]
    # docs/eval keeps summary.json (no rows): a report is made from it alone
    kept = tmp_path / "kept"
    kept.mkdir()
    (kept / "summary.json").write_text(json.dumps(
        {**stored, "spaces": {n: {k: v for k, v in s.items() if k != "rows"}
                              for n, s in stored["spaces"].items()}}))
    assert main([f"expert={kept}", "--out", str(tmp_path / "from_summary")]) == 0
    assert f"| expert | {cell} |" in (tmp_path / "from_summary" / "table.md").read_text()
    assert "± " in (tmp_path / "seeds" / "table.md").read_text()
    # runs of different episodes do not go in one table
    other = run(tmp_path, "other_seed", "seed=9")
    with pytest.raises(ReportError, match="other_seed"):
        build_report({"a": default, "b": other}, tmp_path / "bad")
    with pytest.raises(ReportError, match="other_seed"):
        build_report({"a": [default, other]}, tmp_path / "bad")
    assert main([f"a={tmp_path / 'missing'}", "--out", str(tmp_path / "x")]) == 2


def test_trajectories_round_trip(tmp_path, rng):
    results = []
    for k, outcome in enumerate(("reached", "collision")):
        spec = EpisodeSpec((1.0, 2.0, 0.3), (4.0, 5.0), rng.normal(size=(5 + k, 2)))
        results.append(EpisodeResult(spec, outcome, 10 + k, 2.5, rng.normal(size=(11 + k, 3)),
                                     None if outcome == "reached" else (3.0, 4.0)))
    back = load_results(save_results(tmp_path / "t.npz", results))
    for a, b in zip(results, back, strict=True):
        assert (a.outcome, a.steps, a.collision_at, a.spec.start) == \
            (b.outcome, b.steps, b.collision_at, b.spec.start)
        assert (a.poses == b.poses).all() and (a.spec.path == b.spec.path).all()
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(ValueError, match=r"bad\.npz"):
        load_results(tmp_path / "bad.npz")


def test_mean_interval_covers_the_true_mean_95_percent_of_the_time():
    """Three normal draws per trial (three training seeds): the t interval holds the true mean
    in about 95 % of 4,000 trials (a z interval with the sample deviation, about 81 %)."""
    rng = np.random.default_rng(3)
    draws = rng.normal(0.9, 0.05, size=(4000, 3))
    hits = [lo <= 0.9 <= hi for lo, hi in map(mean_interval, draws)]
    assert np.mean(hits) == pytest.approx(0.95, abs=0.012)
    assert mean_interval([0.4]) == (0.4, 0.4)


def _run_metrics(reached: int, collision: int, episodes: int = 200) -> dict:
    """A stored run's metrics (one space, no rows) with the given outcome counts."""
    share = {"reached": reached / episodes, "collision": collision / episodes,
             "stuck": (episodes - reached - collision) / episodes, "timeout": 0.0,
             "unreachable": 0.0, "unmapped": 0.0, "spl": 0.9, "episodes": episodes}
    return {"seed": 0, "spaces": {"home_h1": dict(share)}, "mean": dict(share)}


def test_outcomes_picture_draws_each_agents_intervals_and_seeds(tmp_path):
    """The pooled Wilson bar spans the interval of the summed counts, the seed bar the
    Student-t interval of the seeds' shares, one circle per seed; a single run gets its own
    Wilson bar and no seed marks. The report writes the picture beside table.md."""
    from neural_rmp.eval.metrics import aggregate_runs
    from neural_rmp.eval.report import outcome_rows
    from neural_rmp.viz.outcomes import outcomes_figure

    seeds = [_run_metrics(180, 4), _run_metrics(184, 2), _run_metrics(186, 1)]
    single = _run_metrics(170, 20)
    single["mean"]["collision_ci95"] = list(wilson_interval(20, 200))
    single["mean"]["reached_ci95"] = list(wilson_interval(170, 200))
    metrics = {"three seeds": aggregate_runs(seeds), "one run": single}
    rows = outcome_rows(metrics, "collision")
    assert rows[0].pooled == pytest.approx(wilson_interval(7, 600))
    assert rows[0].seeds == pytest.approx((0.02, 0.01, 0.005))
    assert rows[0].seeds_interval[1] == pytest.approx(mean_interval([0.02, 0.01, 0.005])[1])
    assert rows[1].pooled == pytest.approx(wilson_interval(20, 200)) and rows[1].seeds == ()
    del single["mean"]["collision_ci95"]  # a run stored without intervals: from its counts
    assert outcome_rows(metrics, "collision")[1].pooled == pytest.approx(wilson_interval(20, 200))
    fig = outcomes_figure({"collision %": rows})
    ax = fig.axes[0]
    bars = {c.get_gid(): c.get_segments() for c in ax.collections if c.get_gid()}
    pooled = [s for c in ax.collections if c.get_gid() == "pooled" for s in c.get_segments()]
    # the first row at the top (y = 1), the second below it
    top = next(s for s in pooled if s[0][1] == 1)
    assert top[:, 0] == pytest.approx(100 * np.array(wilson_interval(7, 600)))
    assert len(bars["seeds_interval"]) == 1
    seed_marks = [line for line in ax.lines if line.get_gid() == "seeds"]
    assert len(seed_marks) == 1 and seed_marks[0].get_xdata() == pytest.approx([2.0, 1.0, 0.5])
    assert [t.get_text() for t in ax.get_yticklabels()] == ["one run", "three seeds"]
    with pytest.raises(ValueError, match="at least one"):
        outcomes_figure({"collision %": []})
    # the report draws it from stored summaries alone
    for name, m in (("s0", seeds[0]), ("s1", seeds[1]), ("s2", seeds[2]), ("one", single)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "summary.json").write_text(json.dumps(m))
    assert main([f"seeds={tmp_path / 's0'},{tmp_path / 's1'},{tmp_path / 's2'}",
                 f"one={tmp_path / 'one'}", "--out", str(tmp_path / "report")]) == 0
    assert (tmp_path / "report" / "outcomes.png").read_bytes()[:4] == b"\x89PNG"
    assert "![outcomes](outcomes.png)" in (tmp_path / "report" / "table.md").read_text()

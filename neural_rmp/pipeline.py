"""The main job's pipeline after the scripted scenarios: data → train → evaluate → export.

Each stage composes the config of the matching command (``python -m neural_rmp.data.generate``,
``train.py``, ``evaluate.py``, ``export_tensorrt.py``) with the main config's overrides and
calls the same function that command calls, writing into the main run directory::

    RUN/train/HEAD/        checkpoints/{last,best}.ckpt, tensorboard/, metrics.json
    RUN/evaluation/AGENT/  metrics.json, table.md, trajectories_SPACE.png, trajectories_SPACE.npz
    RUN/report/            table.md (Table 1 of expert and heads), compare_SPACE.png, report.json
    RUN/export/HEAD.onnx   with HEAD.export.json (parity) and the TensorRT build script

The data lives in the configured ``data.dir`` (``data/demo``), shared by re-runs: complete
shards are kept, so a second run skips generation.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from neural_rmp import heads as head_registry
from neural_rmp.config import ConfigError, compose, group_file

STAGES = ("scenarios", "data", "train", "evaluate", "export")


@dataclass
class PipelineState:
    """What the stages hand on: checkpoints per head, evaluation runs per agent, timings (s)."""

    out: Path
    checkpoints: dict[str, Path] = field(default_factory=dict)
    evaluations: dict[str, Path] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)
    summary: dict = field(default_factory=dict)


def check_stages(cfg: DictConfig) -> list[str]:
    """The configured stages, in pipeline order; unknown names or heads are a config error."""
    stages = [str(s) for s in cfg.stages]
    unknown = [s for s in stages if s not in STAGES]
    if unknown:
        raise ConfigError(f"config key stages names unknown stage(s) {unknown}; known: "
                          f"{list(STAGES)}")
    heads = [str(h) for h in cfg.heads]
    bad = [h for h in heads if h not in head_registry.names()]
    if bad:
        raise ConfigError(f"config key heads names unknown head(s) {bad}; known: "
                          f"{', '.join(head_registry.names())}")
    if "export" in stages and "train" not in stages:
        raise ConfigError("config key stages: export needs the train stage (it exports the "
                          "checkpoints this run trains)")
    return [s for s in STAGES if s in stages]


def _shared(cfg: DictConfig) -> list[str]:
    """Overrides that keep every stage on the main config's vehicle and expert."""
    return [f"vehicle={cfg.vehicle.name}", f"expert={cfg.expert.name}"]


def train_config(cfg: DictConfig, head: str, out: Path) -> DictConfig:
    overrides = [*(str(o) for o in cfg.train_overrides), f"model={head}", *_shared(cfg),
                 f"output_dir={out}"]
    train_cfg = compose("train", overrides)
    OmegaConf.resolve(train_cfg)
    return train_cfg


def stage_data(cfg: DictConfig, state: PipelineState) -> None:
    """Generate the training data's missing shards (every head trains on the same data)."""
    from neural_rmp.data.generate import ensure_shards
    from neural_rmp.data.shards import ShardRecord, read_manifest

    data_cfg = train_config(cfg, str(cfg.heads[0]), state.out / "train" / str(cfg.heads[0]))
    directory = Path(str(data_cfg.data.dir))
    before = set(read_manifest(directory))
    manifest: dict[str, ShardRecord] = ensure_shards(data_cfg)
    expert = [r for r in manifest.values() if r.round == 0]
    reused = sum(r.file in before for r in expert)
    frames = sum(r.frames for r in expert)
    print(f"data: {directory}: {len(expert)} expert shards ({len(expert) - reused} generated "
          f"now, {reused} complete already), {sum(r.episodes for r in expert)} episodes, "
          f"{frames} frames")
    state.summary["data"] = {"dir": str(directory.resolve()), "shards": len(expert),
                             "reused": reused, "frames": frames}


def stage_train(cfg: DictConfig, state: PipelineState) -> None:
    """Train every configured head (one after the other, each on all cores)."""
    from neural_rmp.training.run import train

    state.summary["train"] = {}
    for k, head in enumerate(cfg.heads, start=1):
        head = str(head)
        out = state.out / "train" / head
        print(f"train {k}/{len(cfg.heads)}: head {head} -> {out}")
        metrics, objects = train(train_config(cfg, head, out))
        last = objects["checkpoints"] / "last.ckpt"
        if not last.is_file():
            raise ConfigError(f"training head {head} wrote no checkpoint {last}")
        state.checkpoints[head] = last
        val = {k: round(v, 4) for k, v in metrics.items() if k == "val/loss"}
        state.summary["train"][head] = {"checkpoint": str(last), "epochs": metrics["epoch"],
                                        "parameters": metrics["parameters"], **val}


def evaluation_agent(head: str) -> str:
    """The ``agent=`` that drives a trained head: its own where ``conf/agent/`` has it, else
    ``learned`` (whichever head the checkpoint holds)."""
    agent = head_registry.get(head).agent
    return agent if Path(group_file("agent", agent)).is_file() else "learned"


def evaluation_config(cfg: DictConfig, agent: str, out: Path, ckpt: Path | None) -> DictConfig:
    """The evaluation of ``agent`` (the expert, or a trained head's name with its ``ckpt``)."""
    e = cfg.evaluation
    if ckpt is not None:
        agent = evaluation_agent(agent)
    spaces = ",".join(str(s) for s in e.spaces)
    overrides = [*_shared(cfg), f"agent={agent}", f"episodes={int(e.episodes)}",
                 f"spaces=[{spaces}]", f"n_jobs={e.n_jobs}", f"output_dir={out}",
                 *(str(o) for o in e.overrides)]
    if ckpt is not None:
        overrides.append(f"ckpt={ckpt}")
    return compose("evaluate", overrides)


def stage_evaluate(cfg: DictConfig, state: PipelineState) -> None:
    """The expert and every trained head in closed loop on the same episodes, then Table 1."""
    from neural_rmp.eval.closed_loop import evaluate
    from neural_rmp.eval.report import build_report

    agents: list[tuple[str, Path | None]] = [("expert", None)]
    agents += list(state.checkpoints.items())
    state.summary["evaluation"] = {}
    for agent, ckpt in agents:
        out = state.out / "evaluation" / agent
        print(f"closed loop: {agent} on {list(cfg.evaluation.spaces)}, "
              f"{int(cfg.evaluation.episodes)} episodes each")
        metrics = evaluate(evaluation_config(cfg, agent, out, ckpt))
        state.evaluations[agent] = out
        mean = metrics["mean"]
        state.summary["evaluation"][agent] = {k: mean[k] for k in ("reached", "collision",
                                                                   "stuck", "spl")}
        print(f"  {agent:<9} reached {100 * mean['reached']:5.1f} %  collision "
              f"{100 * mean['collision']:5.1f} %  stuck {100 * mean['stuck']:5.1f} %")
    report = build_report(state.evaluations, state.out / "report")
    state.summary["report"] = {"table": str(state.out / "report" / "table.md"),
                               "figures": report["figures"]}


def stage_export(cfg: DictConfig, state: PipelineState) -> None:
    """Each trained head to ONNX, with the parity check against torch on shard frames."""
    from neural_rmp.deploy.export import export

    state.summary["export"] = {}
    for head, ckpt in state.checkpoints.items():
        onnx = state.out / "export" / f"{head}.onnx"
        overrides = [f"ckpt={ckpt}", f"out={onnx}", *(str(o) for o in cfg.export_overrides)]
        result = export(compose("export", overrides))
        state.summary["export"][head] = {
            "onnx": result["onnx"], "parity_ok": result["parity_ok"],
            "prediction_max_abs": result.get("parity", {}).get("prediction_max_abs")}
        if not result["parity_ok"]:
            raise ConfigError(f"exported {onnx} differs from its checkpoint beyond the "
                              f"tolerances (see {onnx.with_name(head + '.export.json')})")


def pipeline_errors() -> tuple[type[Exception], ...]:
    """Errors of bad configs or inputs that the main job reports in one line (exit 2)."""
    from neural_rmp.data.shards import ShardError
    from neural_rmp.eval.report import ReportError
    from neural_rmp.models.checkpoint import CheckpointError
    from neural_rmp.models.module import NonFiniteLossError
    from neural_rmp.runtime.model_file import ExportError
    from neural_rmp.sim.maps.floorplan import FloorplanError
    from neural_rmp.sim.planning.planner import NoPathError

    return (ConfigError, ShardError, ExportError, ReportError, CheckpointError,
            NonFiniteLossError, FloorplanError, NoPathError)


STAGE_FUNCTIONS = {"data": stage_data, "train": stage_train, "evaluate": stage_evaluate,
                   "export": stage_export}


def run_stages(cfg: DictConfig, stages: list[str], state: PipelineState, write) -> None:
    """Run the stages after ``scenarios`` in order; ``write(summary)`` after each."""
    later = [s for s in stages if s != "scenarios"]
    for k, stage in enumerate(later, start=1):
        print(f"\n=== stage {k}/{len(later)}: {stage} ===", flush=True)
        started = time.perf_counter()
        STAGE_FUNCTIONS[stage](cfg, state)
        state.seconds[stage] = round(time.perf_counter() - started, 1)
        state.summary["seconds"] = dict(state.seconds)
        write(state.summary)


def where_lines(state: PipelineState) -> list[str]:
    """The closing lines: where the table, the figures and the files are."""
    s = state.summary
    lines = [f"\nrun directory: {state.out}"]
    if "report" in s:
        lines.append(f"Table 1 (expert and heads): {s['report']['table']}")
        lines += [f"figure: {f}" for f in s["report"]["figures"]]
    for head, ckpt in state.checkpoints.items():
        lines.append(f"checkpoint {head}: {ckpt} (TensorBoard: "
                     f"tensorboard --logdir {ckpt.parent.parent / 'tensorboard'})")
    for head, e in s.get("export", {}).items():
        lines.append(f"onnx {head}: {e['onnx']} (parity {'ok' if e['parity_ok'] else 'FAILED'})")
    if s.get("data"):
        lines.append(f"data: {s['data']['dir']}")
    lines.append(f"summary: {state.out / 'summary.json'}")
    return lines

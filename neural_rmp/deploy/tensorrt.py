"""TensorRT engines from exported ONNX files: the Python builder when ``tensorrt`` imports,
``trtexec`` when it is on the PATH, otherwise the exact ``trtexec`` command (and a script) to
run on the target (a Jetson builds its own engine: engines do not move between GPUs)."""

from __future__ import annotations

import shlex
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from neural_rmp.io import atomic_path, write_text


@dataclass(frozen=True)
class EngineSpec:
    """Input shapes per name (without the batch), batch range, FP16, workspace in MiB."""

    shapes: dict[str, tuple[int, ...]]
    min_batch: int = 1
    opt_batch: int = 1
    max_batch: int = 32
    fp16: bool = True
    workspace_mb: int = 1024

    def shape(self, name: str, batch: int) -> tuple[int, ...]:
        return (batch, *self.shapes[name])


def trtexec_command(onnx: Path, engine: Path, spec: EngineSpec) -> str:
    """The trtexec line that builds ``engine`` from ``onnx`` with the dynamic batch range."""

    def shapes(batch: int) -> str:
        return ",".join(f"{name}:" + "x".join(str(d) for d in spec.shape(name, batch))
                        for name in spec.shapes)

    parts = ["trtexec", f"--onnx={onnx}", f"--saveEngine={engine}",
             f"--minShapes={shapes(spec.min_batch)}", f"--optShapes={shapes(spec.opt_batch)}",
             f"--maxShapes={shapes(spec.max_batch)}",
             f"--memPoolSize=workspace:{spec.workspace_mb}M"]
    if spec.fp16:
        parts.append("--fp16")
    return " ".join(shlex.quote(p) for p in parts)


def write_build_script(onnx: Path, engine: Path, spec: EngineSpec) -> Path:
    """``NAME.build_engine.sh`` next to ``NAME.onnx``: the trtexec command, run from its folder
    (one script per ONNX file, so several exports can share a folder)."""
    script = onnx.with_name(onnx.stem + ".build_engine.sh")
    command = trtexec_command(Path(onnx.name), Path(engine.name), spec)
    write_text(script, "#!/usr/bin/env bash\n# Build the TensorRT engine on the target "
               "(e.g. the Jetson): engines are specific to a GPU and TensorRT version.\n"
               "# trtexec from the PATH, else where JetPack installs it.\n"
               "set -euo pipefail\ncd \"$(dirname \"$0\")\"\n"
               "trtexec() { \"$(type -P trtexec || echo /usr/src/tensorrt/bin/trtexec)\" "
               "\"$@\"; }\n"
               f"{command}\n")
    script.chmod(0o755)
    return script


def backend() -> str | None:
    """``python`` (the tensorrt package), ``trtexec`` or None."""
    try:
        import tensorrt  # noqa: F401

        return "python"
    except ImportError:
        pass
    return "trtexec" if shutil.which("trtexec") else None


def build_engine(onnx: Path, engine: Path, spec: EngineSpec) -> Path:
    """Build and write ``engine`` (atomically) with whichever backend is present."""
    which = backend()
    if which is None:
        raise RuntimeError("neither the tensorrt Python package nor trtexec is available")
    if which == "trtexec":
        with atomic_path(engine) as tmp:
            command = trtexec_command(onnx, tmp, spec)
            result = subprocess.run(shlex.split(command), capture_output=True, text=True)
            if result.returncode != 0:
                raise RuntimeError(f"trtexec failed on {onnx}: {result.stdout[-2000:]}"
                                   f"{result.stderr[-2000:]}")
        return engine
    import tensorrt as trt

    logger = trt.Logger(trt.Logger.WARNING)
    builder = trt.Builder(logger)
    flags = 0
    if hasattr(trt.NetworkDefinitionCreationFlag, "EXPLICIT_BATCH"):  # TensorRT < 10
        flags = 1 << int(trt.NetworkDefinitionCreationFlag.EXPLICIT_BATCH)
    network = builder.create_network(flags)
    parser = trt.OnnxParser(network, logger)
    if not parser.parse(onnx.read_bytes()):
        errors = "; ".join(str(parser.get_error(i)) for i in range(parser.num_errors))
        raise RuntimeError(f"TensorRT cannot parse {onnx}: {errors}")
    config = builder.create_builder_config()
    config.set_memory_pool_limit(trt.MemoryPoolType.WORKSPACE, spec.workspace_mb << 20)
    if spec.fp16:
        config.set_flag(trt.BuilderFlag.FP16)
    profile = builder.create_optimization_profile()
    for name in spec.shapes:
        profile.set_shape(name, spec.shape(name, spec.min_batch), spec.shape(name, spec.opt_batch),
                          spec.shape(name, spec.max_batch))
    config.add_optimization_profile(profile)
    serialized = builder.build_serialized_network(network, config)
    if serialized is None:
        raise RuntimeError(f"TensorRT could not build an engine from {onnx}")
    with atomic_path(engine) as tmp:
        tmp.write_bytes(bytes(serialized))
    return engine

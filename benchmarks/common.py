"""Helpers shared by the benchmark scripts: one-core pinning, timing, table and JSON output."""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def pin_one_core() -> str:
    """Run on one core with single-threaded BLAS (call before numpy is imported)."""
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = "1"
    try:
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    except (AttributeError, OSError):
        return "threads=1 (affinity not settable)"
    return f"core {min(os.sched_getaffinity(0))}, threads=1"


def rate(fn: Callable[[], object], items_per_call: int, min_time: float, repeats: int) -> float:
    """Median items per second of ``fn`` over ``repeats`` timed runs of at least ``min_time``."""
    fn()  # warm-up
    calls = 1
    while True:
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        elapsed = time.perf_counter() - start
        if elapsed >= min_time / 4:
            break
        calls *= 2
    calls = max(1, int(calls * min_time / max(elapsed, 1e-9)))
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(calls):
            fn()
        rates.append(items_per_call * calls / (time.perf_counter() - start))
    return statistics.median(rates)


def parser(description: str) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=description)
    p.add_argument("--quick", action="store_true", help="short timings (smoke run)")
    p.add_argument("--json", type=Path, default=None, help="write the results as JSON here")
    return p


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo (the VM's host can change between runs)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return "unknown"


def environment() -> dict:
    import numpy

    return {"python": platform.python_version(), "numpy": numpy.__version__,
            "machine": platform.machine(), "processor": platform.processor() or "unknown",
            "cpu_model": cpu_model(), "cpus": os.cpu_count()}


def print_table(headers: Sequence[str], rows: Sequence[Sequence[object]]) -> None:
    cells = [[str(h) for h in headers]] + [[str(c) for c in r] for r in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(headers))]
    for j, row in enumerate(cells):
        print("  ".join(c.rjust(w) for c, w in zip(row, widths, strict=True)))
        if j == 0:
            print("  ".join("-" * w for w in widths))


def write_json(path: Path | None, payload: dict) -> None:
    if path is None:
        return
    from neural_rmp.io import write_json as atomic_write_json

    atomic_write_json(path, payload)
    print(f"wrote {path}")


def command_line() -> str:
    return " ".join(["python", *sys.argv])

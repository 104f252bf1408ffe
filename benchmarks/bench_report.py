#!/usr/bin/env python
"""Benchmark of `eectl report`: where one report's time goes, and the two whole-process measures of issue 35.

Run from the repository root::

    python benchmarks/bench_report.py                      # robots/ppr.toml, 3 runs of each measure
    python benchmarks/bench_report.py --robot robots/prr.toml --runs 5 --all-runs 0

1. The split of one report, in this process, each run with a fresh, empty ``EECTL_CACHE_DIR``
   and the formulas' in-process cache emptied: the analysis and the plan (cold), the
   reproduction of the paper's values (its robots only), the figures (their data, then every
   figure drawn as SVG and PDF), the typesetting (the template's formulas), the rest of the
   HTML, and the PDF (WeasyPrint).  Then the same with the analysis, the plan, the figure
   data and the formulas' drawings cached, as a second ``eectl report`` finds them.
2. ``eectl report ROBOT`` as a whole process, its analysis and plan cached (the cache is filled
   by one run first, not counted); target <= 8 s.
3. ``eectl report --all robots/`` as a whole process, cold (a fresh cache each run); target <= 30 s.
4. The floor, ``python -c "import numpy, scipy.integrate"``, run beside 2. and 3.

2. and 3. also give the CPU seconds of the processes (user + system, ``report --all``'s workers
included), which a shared machine's load changes less than the wall.

Each table gives the median, min and max of the counted runs, and the load average at the start.
This file is not a test: it lives outside ``tests/`` and is not collected by pytest.
"""

from __future__ import annotations

import argparse
import functools
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # the working tree's eectl, even if not installed

#: Targets of issue 35, item 1.
ONE_CACHED_MAX_S, ALL_COLD_MAX_S = 8.0, 30.0
FLOOR = [sys.executable, "-c", "import numpy, scipy.integrate"]
STAGES = ("analysis", "plan", "reproduction", "figures", "typesetting", "HTML", "PDF")


def eectl_command() -> list[str]:
    """The `eectl` console script beside this interpreter, else ``python -m eectl``."""
    beside = Path(sys.executable).parent / "eectl"
    return [str(beside)] if beside.is_file() and os.access(beside, os.X_OK) else [sys.executable, "-m", "eectl"]


def wall(cmd: list[str], env: dict, cpu: list | None = None) -> float:
    """Seconds of ``cmd`` as a whole process; its CPU seconds (user + system, with the processes
    it waited for) are appended to ``cpu``: on a shared machine they vary less than the wall."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(cmd, env=env, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    if done.returncode != 0:
        sys.exit(f"benchmark: {' '.join(cmd)} exited with {done.returncode}:\n{done.stderr.decode(errors='replace')}")
    seconds = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if cpu is not None:
        cpu.append(after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime)
    return seconds


# ---------------------------------------------------------------------------- the split, in process


def _timing_typesetter(spent: dict):
    """Wrap the public methods of `typeset.Typesetter`: the seconds spent in them (outermost calls)
    accumulate in ``spent["typesetting"]``."""
    from eectl.reporting import typeset

    depth = [0]

    def timed(method):
        @functools.wraps(method)
        def wrapper(*args, **kwargs):
            depth[0] += 1
            start = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                depth[0] -= 1
                if not depth[0]:
                    spent["typesetting"] += time.perf_counter() - start

        return wrapper

    for name in ("math", "expression", "matrix", "equation", "product", "numbers"):
        setattr(typeset.Typesetter, name, timed(getattr(typeset.Typesetter, name)))


def split(robot: Path, cache: Path, spent: dict) -> dict:
    """One report of ``robot`` stage by stage (as `build_report` makes it), with ``cache`` as the cache."""
    from eectl.defaults import GRID
    from eectl.pipeline import cached_analysis, cached_steer
    from eectl.reporting import render, typeset
    from eectl.reporting.figure_set import figures
    from eectl.reporting.maps import cached_figure_data
    from eectl.reporting.reproduction import paper_robot, reproduction
    from eectl.store.files import read_robot_bytes

    os.environ["EECTL_CACHE_DIR"] = str(cache)
    typeset.draw.cache_clear()
    times = dict.fromkeys(STAGES, 0.0)

    def timed(stage, function, *args, **kwargs):
        start = time.perf_counter()
        result = function(*args, **kwargs)
        times[stage] += time.perf_counter() - start
        return result

    analysis = timed("analysis", cached_analysis, robot, grid=GRID, passive=None, symbolic=False)
    steer = timed("plan", cached_steer, robot)
    paper = paper_robot(robot)
    repro = timed("reproduction", reproduction, paper, robot.parent) if paper else None
    data = timed("figures", cached_figure_data, robot, analysis, steer)
    plots = timed("figures", figures, analysis, steer, data, repro, render.Beyond())
    spent["typesetting"] = 0.0
    html = timed(
        "HTML", render.render_html, analysis, steer, data, repro, None, read_robot_bytes(robot), robot.name, plots
    )
    times["typesetting"], times["HTML"] = spent["typesetting"], times["HTML"] - spent["typesetting"]
    timed("PDF", render.render_pdf, html)
    return times


def table(title: str, rows: list[tuple[str, list[float], str]]) -> None:
    print(f"\n{title}\n| measure | median | min | max | target |\n| --- | --- | --- | --- | --- |")
    for name, values, target in rows:
        print(f"| {name} | {statistics.median(values):.2f} s | {min(values):.2f} s | {max(values):.2f} s | {target} |")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--robot", type=Path, default=REPO / "robots" / "ppr.toml", help="robot of the split and of 2.")
    parser.add_argument("--runs", type=int, default=3, help="counted runs of the split and of 2. (default 3)")
    parser.add_argument("--all-runs", type=int, default=3, help="counted runs of report --all (default 3; 0: skip)")
    args = parser.parse_args(argv)
    if args.runs < 1 or args.all_runs < 0:
        parser.error("--runs must be >= 1 and --all-runs >= 0")
    robot = args.robot.resolve()
    print(
        f"eectl report benchmark: {robot.name}, python {sys.version.split()[0]}, {os.cpu_count()} CPUs, "
        f"load average {os.getloadavg()[0]:.1f} at the start, {args.runs} runs (--all: {args.all_runs})"
    )
    spent = {"typesetting": 0.0}
    _timing_typesetter(spent)
    with tempfile.TemporaryDirectory(prefix="eectl-bench-report-") as tmp:
        scratch = Path(tmp)
        cold, warm = [], []
        for i in range(args.runs):
            cache = scratch / f"split{i}"
            cold.append(split(robot, cache, spent))
            warm.append(split(robot, cache, spent))
        for title, runs in (("cold (empty cache)", cold), ("analysis, plan, figure data and formulas cached", warm)):
            rows = [(stage, [r[stage] for r in runs], "") for stage in STAGES]
            rows.append(("total", [sum(r.values()) for r in runs], ""))
            table(f"The split of one report of {robot.name}, in process, {title}:", rows)

        env = {**os.environ, "EECTL_CACHE_DIR": str(scratch / "one")}
        one = eectl_command() + ["report", str(robot), "--out", str(scratch / "one-out")]
        wall(one, env)  # fills the cache: not counted
        cached, floor, cached_cpu, every_cpu = [], [], [], []
        for _ in range(args.runs):  # alternated with the floor
            cached.append(wall(one, env, cached_cpu))
            floor.append(wall(FLOOR, env))
        every = []
        for i in range(args.all_runs):
            env = {**os.environ, "EECTL_CACHE_DIR": str(scratch / f"all{i}")}
            out = ["--out", str(scratch / f"out{i}")]
            every.append(wall(eectl_command() + ["report", "--all", "robots/", *out], env, every_cpu))
            floor.append(wall(FLOOR, env))
    rows = [(f"eectl report {robot.name}, analysis and plan cached", cached, f"<= {ONE_CACHED_MAX_S:g} s")]
    rows.append(("the same, CPU (user + system)", cached_cpu, ""))
    if every:
        rows.append(("eectl report --all robots/, cold", every, f"<= {ALL_COLD_MAX_S:g} s"))
        rows.append(("the same, CPU (user + system, its workers included)", every_cpu, ""))
    rows.append(("floor: import numpy, scipy.integrate", floor, ""))
    table("Whole processes, wall (and CPU):", rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())

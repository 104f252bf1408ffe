#!/usr/bin/env python
"""Benchmark of `eectl analyze` against the performance targets of the issue.

Run from anywhere::

    python benchmarks/bench_analyze.py [--runs N]

It measures, with the standard library only (subprocess, time.perf_counter
and resource.getrusage for the children's CPU time):

1. ``eectl analyze robots/prr.toml --no-cache`` as a whole process, cold:
   a fresh, empty ``EECTL_CACHE_DIR`` for every run, ``--out`` in a temporary folder;
2. ``eectl analyze robots/prr.toml`` warm (cache hit; the cache is filled first);
3. the floor, ``python -c "import numpy, scipy.integrate"``;
4. the ratio warm / floor, pair by pair (warm and floor run in turn, A B A B ...),
   as the median of the per-pair ratios;
5. the grid throughput of ``sweep_condition26`` (condition (26) on PRR, q1
   passive, psi of (28)) in configuration points per second, in process.

Each measure has one warm-up run that is not counted; the table gives the
median, min and max of the counted runs, next to the targets of the issue.
This file is not a test: it lives outside ``tests/`` and is not collected by pytest.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ROBOT = REPO / "robots" / "prr.toml"

#: Targets of the issue.
COLD_MAX_S = 3.0
WARM_OVER_FLOOR_MAX = 1.3
GRID_MIN_POINTS_PER_S = 2e7

FLOOR = [sys.executable, "-c", "import numpy, scipy.integrate"]


def eectl_command() -> list[str]:
    """The installed `eectl` console script of this interpreter (not a version-manager shim)."""
    beside = Path(sys.executable).parent / "eectl"
    if beside.is_file() and os.access(beside, os.X_OK):
        return [str(beside)]
    found = shutil.which("eectl")
    if found:
        return [found]
    return [sys.executable, "-m", "eectl"]


# ----------------------------------------------------------------------------
# Whole-process timing


class Sample:
    __slots__ = ("wall", "cpu")

    def __init__(self, wall: float, cpu: float):
        self.wall, self.cpu = wall, cpu


def run_once(cmd: list[str], env: dict) -> Sample:
    """Run cmd to completion; wall seconds and the child's user + sys CPU seconds."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    proc = subprocess.run(cmd, env=env, cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        sys.exit(f"benchmark: {' '.join(cmd)} exited with {proc.returncode}:\n{proc.stderr.decode(errors='replace')}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return Sample(wall, cpu)


def bench_cold(runs: int, scratch: Path) -> list[Sample]:
    samples = []
    for i in range(runs + 1):  # the first is the warm-up
        cache = Path(tempfile.mkdtemp(prefix=f"cold{i}-cache-", dir=scratch))
        out = Path(tempfile.mkdtemp(prefix=f"cold{i}-out-", dir=scratch))
        env = {**os.environ, "EECTL_CACHE_DIR": str(cache)}
        cmd = eectl_command() + ["analyze", str(ROBOT), "--no-cache", "--out", str(out)]
        sample = run_once(cmd, env)
        if i:
            samples.append(sample)
    return samples


def bench_warm_and_floor(runs: int, scratch: Path) -> tuple[list[Sample], list[Sample]]:
    cache = Path(tempfile.mkdtemp(prefix="warm-cache-", dir=scratch))
    out = Path(tempfile.mkdtemp(prefix="warm-out-", dir=scratch))
    env = {**os.environ, "EECTL_CACHE_DIR": str(cache)}
    warm_cmd = eectl_command() + ["analyze", str(ROBOT), "--out", str(out)]
    run_once(warm_cmd, env)  # fill the cache (a cold run), not counted
    warm, floor = [], []
    for i in range(runs + 1):  # pair by pair, A B A B ...; the first pair is the warm-up
        a = run_once(warm_cmd, env)
        b = run_once(FLOOR, env)
        if i:
            warm.append(a)
            floor.append(b)
    return warm, floor


# ----------------------------------------------------------------------------
# Grid throughput, in process


def bench_grid(runs: int, n_points: int) -> tuple[list[float], int, float]:
    """Points per second of sweep_condition26 over an n_points x n_points (q2, q3) grid."""
    sys.path.insert(0, str(REPO))  # the working tree's eectl, even if not installed
    from eectl.analysis.controllability import grid_axes, psi_matrix, sweep_condition26
    from eectl.analysis.linearization import linearize
    from eectl.model.dynamics import derive
    from eectl.model.robot import load_robot

    start = time.perf_counter()
    robot = load_robot(ROBOT)
    dyn = derive(robot)
    passive = (robot.coordinates.index("q1"),)
    lin = linearize(dyn, passive)
    psi = psi_matrix(lin, "triangular")
    setup = time.perf_counter() - start

    coords, axes = grid_axes(lin, [lin.rank_det] + list(psi), n_points, robot.ranges)
    points = 1
    for axis in axes:
        points *= len(axis)
    if points != n_points**2:
        sys.exit(f"benchmark: expected a 2-D grid, got coordinates {[str(c) for c in coords]}")

    rates = []
    for i in range(runs + 1):  # the first is the warm-up
        start = time.perf_counter()
        sweep_condition26(lin, psi, n_points, robot.ranges)
        elapsed = time.perf_counter() - start
        if i:
            rates.append(points / elapsed)
    return rates, points, setup


# ----------------------------------------------------------------------------
# Report


def stats(values):
    return statistics.median(values), min(values), max(values)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=5, help="counted runs of each whole-process measure (default 5)")
    parser.add_argument("--grid-runs", type=int, default=3, help="counted runs of the grid sweep (default 3)")
    parser.add_argument("--grid", type=int, default=2001, help="grid points per coordinate (default 2001)")
    args = parser.parse_args(argv)
    if args.runs < 1 or args.grid_runs < 1 or args.grid < 2:
        parser.error("--runs and --grid-runs must be >= 1, --grid >= 2")

    print(
        f"eectl benchmark: {ROBOT.relative_to(REPO)}, python {sys.version.split()[0]}, "
        f"{os.cpu_count()} CPUs, {args.runs} runs after 1 warm-up (grid: {args.grid_runs} runs)"
    )
    print(f"eectl command: {' '.join(eectl_command())}")

    with tempfile.TemporaryDirectory(prefix="eectl-bench-") as tmp:
        scratch = Path(tmp)
        cold = bench_cold(args.runs, scratch)
        warm, floor = bench_warm_and_floor(args.runs, scratch)
    ratios = [w.wall / f.wall for w, f in zip(warm, floor)]
    rates, points, setup = bench_grid(args.grid_runs, args.grid)

    cold_med = stats([s.wall for s in cold])
    warm_med = stats([s.wall for s in warm])
    floor_med = stats([s.wall for s in floor])
    ratio_med = stats(ratios)
    rate_med = stats(rates)

    def verdict(ok):
        return "met" if ok else "NOT MET"

    rows = [
        ("cold  analyze --no-cache, wall s", cold_med, "<= 3 s", verdict(cold_med[0] <= COLD_MAX_S)),
        ("      (cpu s, user+sys)", stats([s.cpu for s in cold]), "", ""),
        ("warm  analyze (cache hit), wall s", warm_med, "", ""),
        ("      (cpu s, user+sys)", stats([s.cpu for s in warm]), "", ""),
        ("floor import numpy, scipy.integrate, wall s", floor_med, "", ""),
        ("      (cpu s, user+sys)", stats([s.cpu for s in floor]), "", ""),
        ("warm / floor, per pair", ratio_med, "<= 1.3 x", verdict(ratio_med[0] <= WARM_OVER_FLOOR_MAX)),
        (
            f"grid  sweep_condition26 {args.grid}^2 = {points} pts, pts/s",
            rate_med,
            ">= 2e7",
            verdict(rate_med[0] >= GRID_MIN_POINTS_PER_S),
        ),
    ]

    def fmt(x):
        return f"{x:.3g}" if x >= 1e5 else f"{x:.3f}"

    width = max(len(r[0]) for r in rows)
    print()
    print(f"{'measure':<{width}}  {'median':>9}  {'min':>9}  {'max':>9}  {'target':<9} status")
    print("-" * (width + 50))
    for name, (med, lo, hi), target, status in rows:
        print(f"{name:<{width}}  {fmt(med):>9}  {fmt(lo):>9}  {fmt(hi):>9}  {target:<9} {status}")
    print()
    print(
        f"grid setup (load, derive, linearize, psi), one run: {setup:.2f} s; sweep median {points / rate_med[0]:.2f} s"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())

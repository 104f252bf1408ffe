#!/usr/bin/env python
"""Monte Carlo robustness of the Sect. 6.1 plan (issue 15, part 6): a benchmark, not a timed test.

    python benchmarks/bench_robustness.py [--trials N] [--perturb 0.05,0.10] [--workers 1,2]

For each P it runs ``eectl.studies.robustness.robustness`` on robots/ppr.toml with N seeded plants, open
loop and re-planned (tolerance 1e-4), and prints the fraction of trials within the tolerance, the
median / 95th percentile / worst final error of each, the cycles the re-planning needed, and the
trials per second of the Dask run (the local cluster's start included, the plan from the cache).
With several worker counts, the first P is run once per count: the scaling, and a check that the
results are the same whatever the count.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from eectl.studies.robustness import robustness

ROBOT = Path(__file__).resolve().parents[1] / "robots" / "ppr.toml"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--perturb", default="0.05,0.10")
    parser.add_argument("--workers", default="2")
    args = parser.parse_args()
    counts = [int(w) for w in args.workers.split(",")]
    robustness(ROBOT, perturb=0.01, trials=1, workers=1)  # fills the cache with the plan
    print(
        f"{'P':>5} {'workers':>7} {'trials/s':>9}  {'run':<10} {'within 1e-4':>11} {'median':>9} {'p95':>9} "
        f"{'worst':>9} {'cycles (median/p95/max)':>24}"
    )
    first = None
    for i, p in enumerate(float(x) for x in args.perturb.split(",")):
        for w in counts if i == 0 else counts[-1:]:
            t = time.perf_counter()
            doc = robustness(ROBOT, perturb=p, trials=args.trials, replan=True, workers=w)
            rate = args.trials / (time.perf_counter() - t)
            if i == 0:
                first = first or doc["results"]
                assert doc["results"] == first, "results differ with the number of workers"
            for key in ("open_loop", "replanned"):
                r = {k: float("inf") if v is None else v for k, v in doc[key].items()}
                c = r.get("cycles")
                cycles = "" if not c else f"{c['median']:g}/{c['p95']:g}/{c['max']}"
                print(
                    f"{p:>5g} {w:>7} {rate:>9.2f}  {key:<10} {100 * r['within_tolerance']:>10.1f}% "
                    f"{r['median']:>9.2e} {r['p95']:>9.2e} {r['worst']:>9.2e} {cycles:>24}"
                )


if __name__ == "__main__":
    main()

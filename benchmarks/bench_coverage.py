"""Coverage of `eectl steer` on random tasks (issue 13, part 4): a benchmark, not a timed test.

For every robot file in robots/ it draws N seeded tasks: start and goal uniform in the joint
ranges, the start at rest (set "rest") and, in a second set, with a random start velocity
(set "moving", each component uniform in [-0.1, 0.1] per second); half of each set with the
file's [steer].passive, half letting eectl choose.  Each task is planned and verified on the
full model as `eectl steer --no-cache` does it, under a deadline, and falls in one class:

- reached: the plan's full-model end state is within 1e-6 of the goal (eectl's own check);
- refused: eectl says why it cannot (exit status 1 or 2 with a reason), e.g. a start on the
  singular set of the chosen partition, or no plan under the bounds;
- failed: anything else (the deadline, an internal error).

A task counts as "off the singular sets" when its start and its goal are each, by the margin
MARGIN of normalized |det (5)|, off the singular set of some admissible partition (the goal off
the file's partition's when it is given: that partition's cycles end the plan).  Printed per
robot and set: the counts, the plan time (median, 95th percentile, max; plan and full-model
verification), the maneuver time and the full-model terminal error of the reached tasks, and
the reasons of the refusals, grouped.

Vertical robots (issue 32, part 4; ``--vertical`` adds VERTICAL): a goal must be an equilibrium
of (9) (f~(q, 0) = 0, gravity carried by the active coordinates), so there start and goal are
drawn as above and then moved to an equilibrium along their last revolute coordinate
(`equilibrium`); their targets: >= 95 % of the tasks off the singular sets reached, each in
<= 10 s, every refusal with its reason.

Usage: python benchmarks/bench_coverage.py [--tasks N] [--seed S] [--deadline SECONDS] [--robot NAME]
[--file PATH] [--vertical] [--joints]: ``--file tests/data/robots/rrr_horizontal.toml`` adds the
all-general 3R of issue 13 (no [steer].passive: eectl chooses in every task); ``--joints`` the 3R
with a free third joint, driven by torques at its first two joints.
"""

from __future__ import annotations

import argparse
import collections
import itertools
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
MARGIN = 0.02
SPEED = 0.1
#: The vertical robots of ``--vertical``: gravity moves q_b at rest, the tasks go from equilibria
#: to equilibria.
VERTICAL = [
    ROOT / "tests" / "data" / "robots" / "ppr_sloped_vertical.toml",
    ROOT / "tests" / "data" / "robots" / "rrr_vertical.toml",
]
#: The robots of ``--joints``, driven by joint torques ([actuation]): the 3R whose third joint is free.
JOINTS = [ROOT / "tests" / "data" / "field" / "arm3_passive.toml"]
#: Points of the last revolute coordinate's range `equilibrium` looks for f~(q, 0) = 0 on.
EQUILIBRIUM_POINTS = 361


def tasks(robot, n, seed, moving, model=None):
    """(start, start velocity, goal, the file's passive or None: chosen by eectl) of n tasks, seeded;
    with ``model`` (a partition's, under gravity), start and goal at equilibria (`equilibrium`)."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array(robot.ranges).T
    out = []
    for i in range(n):
        start, goal = rng.uniform(lo, hi), rng.uniform(lo, hi)
        if model is not None:
            start, goal = equilibrium(model, robot, start, rng), equilibrium(model, robot, goal, rng)
        velocity = rng.uniform(-SPEED, SPEED, robot.n) if moving else np.zeros(robot.n)
        passive = robot.steer.passive if i % 2 == 0 else None
        out.append((tuple(start), tuple(velocity), tuple(goal), passive))
    return out


def equilibrium(model, robot, q, rng):
    """``q`` with its last revolute coordinate moved to an equilibrium of ``model``'s (9), f~(q, 0) = 0
    (the same for every partition off its singular set): one of the roots on its range, at random;
    ``q`` itself where there is none."""
    from scipy.optimize import brentq

    k = max(i for i, joint in enumerate(robot.joints) if joint.type == "revolute")
    grid = np.linspace(*robot.ranges[k], EQUILIBRIUM_POINTS)

    def f(x):
        p = np.array(q, dtype=float)
        p[k] = x
        return float(model.reduced(p, np.zeros_like(p))[0][0])

    values = [f(x) for x in grid]
    roots = [
        brentq(f, a, b, xtol=1e-15)
        for a, b, fa, fb in zip(grid, grid[1:], values, values[1:])
        if np.isfinite(fa) and np.isfinite(fb) and fa * fb < 0
    ]
    roots = [x for x in roots if abs(f(x)) <= 1e-12]  # not the poles on the singular set
    if not roots:
        return q
    p = np.array(q, dtype=float)
    p[k] = roots[rng.integers(len(roots))]
    return p


def off_singular_sets(models, start, goal, passive):
    """Whether the start and the goal are each off the singular set of some admissible partition
    (margin MARGIN); with a given partition, the goal off that one's (its cycles end the plan)."""

    def clear(q, names):
        return abs(models[names].det(np.array(q))) > MARGIN

    goal_partitions = [k for k in models if passive is None or sorted(k) == sorted(passive)]
    return any(clear(start, k) for k in models) and any(clear(goal, k) for k in goal_partitions)


def without_passive(path: Path, folder: Path) -> Path:
    """A copy of the robot file without [steer].passive, so that eectl chooses the partition."""
    lines = path.read_text().splitlines(keepends=True)
    copy = folder / path.name
    copy.write_text("".join(x for x in lines if not x.startswith("passive =")))
    return copy


def run(path, n, seed, deadline_s, folder):
    from eectl.analysis.linearization import linearize
    from eectl.errors import BadInputError, ComputationError, DeadlineExceeded
    from eectl.limits import deadline
    from eectl.model.dynamics import derive
    from eectl.model.robot import load_robot
    from eectl.pipeline import cached_analysis
    from eectl.steering.model import NumericModel
    from eectl.steering.request import resolve_options
    from eectl.steering.run import run_steer

    robot, chooser = load_robot(path), load_robot(without_passive(path, folder))
    if robot.n - robot.m != 1:
        return None
    analysis = cached_analysis(path, grid=101, passive=None, symbolic=False)
    dyn = derive(robot)
    models = {
        p.passive: NumericModel.build(linearize(dyn, robot.passive_indices(p.passive)), p.form, robot.ranges)
        for p in analysis.admissible
    }
    from eectl.steering.gravity import drift_scale

    drifting = next((m for m in models.values() if drift_scale(m) > 0), None)  # None: any configuration
    rows = []
    for label, moving in (("rest", False), ("moving", True)):
        for start, velocity, goal, passive in tasks(robot, n, seed, moving, drifting):
            given = {"start": start, "start_velocity": velocity, "goal": goal, "passive": passive}
            row = {
                "set": label,
                "off": off_singular_sets(models, start, goal, passive),
                "mode": "file's passive" if passive is not None else "eectl chooses",
            }
            began = time.perf_counter()
            which = robot if passive is not None else chooser
            try:
                with deadline(deadline_s, lambda: "planning"):
                    doc, _, timing = run_steer(which, analysis, resolve_options(which, **given))
                row.update(
                    kind="reached",
                    plan_s=timing["plan_s"] + timing["verify_s"],
                    maneuver_s=doc["total_time"],
                    error=doc["final_error"],
                    switched=any("passive" in s for s in doc["segments"]),
                )
            except DeadlineExceeded:
                row.update(kind="failed", reason=f"over the {deadline_s:g} s deadline")
            except (ComputationError, BadInputError) as error:
                row.update(kind="refused", reason=_reason(str(error)))
            except Exception as error:  # noqa: BLE001 - a benchmark classifies every outcome
                row.update(kind="failed", reason=f"{type(error).__name__}: {error}"[:120])
            row["wall_s"] = time.perf_counter() - began
            rows.append(row)
    return rows


def _reason(message):
    """A refusal's reason without its numbers, so that alike reasons group."""
    import re

    return re.sub(r"-?\d+(\.\d+)?(e-?\d+)?", "#", message)[:160]


def _stats(values):
    if not values:
        return "-"
    v = np.array(values)
    return f"median {np.median(v):.3g}, p95 {np.percentile(v, 95):.3g}, max {v.max():.3g}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", type=int, default=10, help="tasks per robot and set (default 10)")
    parser.add_argument("--seed", type=int, default=20261216)
    parser.add_argument("--deadline", type=float, default=30.0, help="seconds per task (default 30)")
    parser.add_argument("--robot", action="append", help="only this robot file name (repeatable)")
    parser.add_argument(
        "--file", action="append", type=Path, default=[], help="also this robot file, from anywhere (repeatable)"
    )
    parser.add_argument("--vertical", action="store_true", help="also the vertical robots of VERTICAL")
    parser.add_argument("--joints", action="store_true", help="also the joint-driven robots of JOINTS")
    args = parser.parse_args()
    os.environ.setdefault("EECTL_CACHE_DIR", str(Path("/tmp") / "eectl-bench-coverage-cache"))
    paths = sorted((ROOT / "robots").glob("*.toml"))
    if args.robot or args.file or args.vertical or args.joints:
        paths = [p for p in paths if p.stem in (args.robot or ())]
    paths += [p.resolve() for p in args.file] + (VERTICAL if args.vertical else []) + (JOINTS if args.joints else [])
    total = collections.Counter()
    folder = Path(tempfile.mkdtemp(prefix="eectl-bench-coverage-"))
    for path in paths:
        rows = run(path, args.tasks, args.seed, args.deadline, folder)
        if rows is None:
            print(f"{path.name}: not n - m = 1, skipped")
            continue
        for label, mode in itertools.product(("rest", "moving"), ("file's passive", "eectl chooses")):
            part = [r for r in rows if r["set"] == label and r["mode"] == mode]
            if not part:  # a file without [steer].passive: eectl chooses in every task
                continue
            counts = collections.Counter(r["kind"] for r in part)
            off = [r for r in part if r["off"]]
            reached_off = sum(r["kind"] == "reached" for r in off)
            reached = [r for r in part if r["kind"] == "reached"]
            total.update({"tasks": len(part), "off": len(off), "reached_off": reached_off, **counts})
            if mode == "eectl chooses":
                total.update({"chosen_off": len(off), "chosen_reached_off": reached_off})
            print(
                f"{path.name} [{label}, {mode}]: {len(part)} tasks, reached {counts['reached']}, refused "
                f"{counts['refused']}, failed {counts['failed']}; off the singular sets {len(off)}, of which "
                f"reached {reached_off}"
            )
            print(
                f"  plan + verification [s]: {_stats([r['plan_s'] for r in reached])}; "
                f"{sum(r['switched'] for r in reached)} of the reached change partition on the way"
            )
            print(f"  wall per task [s]: {_stats([r['wall_s'] for r in part])}")
            print(f"  maneuver [s]: {_stats([r['maneuver_s'] for r in reached])}")
            print(f"  terminal error: {_stats([r['error'] for r in reached])}")
            for reason, k in collections.Counter(r["reason"] for r in part if "reason" in r).most_common():
                print(f"  {k} x {reason}")
    if total["chosen_off"]:
        print(
            f"eectl choosing the partition: of {total['chosen_off']} tasks off the singular sets, reached "
            f"{total['chosen_reached_off']} ({100 * total['chosen_reached_off'] / total['chosen_off']:.0f} %)"
        )
    if total["off"]:
        print(
            f"all: {total['tasks']} tasks, reached {total['reached']}, refused {total['refused']}, failed "
            f"{total['failed']}; off the singular sets {total['off']}, reached "
            f"{total['reached_off']} ({100 * total['reached_off'] / total['off']:.0f} %)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())

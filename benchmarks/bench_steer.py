#!/usr/bin/env python
"""Benchmark of `eectl steer` against CasADi + IPOPT on the Sect. 6.1 task.

Run from anywhere (CasADi is a benchmark-only dependency: ``pip install casadi``)::

    python benchmarks/bench_steer.py [--runs N] [--intervals 100] [--rk4-steps 1]

The task is the one of Sect. 6.1 and of the ``[steer]`` table of
``robots/ppr.toml``: q^I = (0, 0.5, 0), q'^I = (0, 0.05, 0), goal q = 0 at rest,
q_b = q2 passive, horizon 8 s, |u_i| <= 1.  It is solved two ways:

1. eectl: ``cached_steer(robots/ppr.toml, use_cache=False)``; the figure timed is
   ``SteerResult.timing["plan_s"]`` (not in steer.json) (phase 1 + the rectangular cycles solved for
   U*, without building the numeric model and without the full-model check);
   the terminal error and the peak force are the full-model figures of
   steer.json (``final_error``, ``max_force``), the input energy is the sum of
   |u|^2 (t1 - t0) over its ``segments``.
2. CasADi + IPOPT: direct multiple shooting with N intervals over the fixed
   horizon T = 8 s, piecewise-constant u, RK4 (``--rk4-steps`` steps per
   interval), |u_i| <= 1, |q3| <= 1.2, minimum of the integral of |u|^2,
   ``expand=True``, IPOPT with ``detect_simple_bounds=True``.  Its dynamics are
   the reduced model (8)-(9), q_a'' = u, q_b'' = f~ + G~ u, built from eectl's
   own symbolic f~ and G~ (derive + linearize with q2 passive) converted to
   CasADi by ``sympy.lambdify`` with CasADi's sin, cos, tan; nothing is typed
   in by hand.  The figure timed is the wall clock of ``solver(...)`` (building
   the NLP is not counted).  Its piecewise-constant u is then run through
   eectl's full model (3) with F from (7) (``eectl.steering.simulation.simulate``, the
   same check eectl's own plans get), which gives its terminal error and peak
   force.

The two are run in turn (eectl, CasADi, eectl, CasADi, ...) after one warm-up
pair; the table gives median, min and max and the ratio CasADi / eectl pair by
pair (the median of the per-pair ratios, so a drift in the machine's speed
cancels).  This file is not a test: it lives outside ``tests/`` and is not
collected by pytest.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
ROBOT = REPO / "robots" / "ppr.toml"

#: Targets of the issue.
SPEEDUP_MIN = 10.0
SPEEDUP_AIM = 50.0
ERROR_MAX = 1e-9

#: Bound on |q3| in the CasADi problem (away from the singular set q3 = pi/2 of (20)).
Q3_MAX = 1.2


def need_casadi():
    try:
        import casadi
    except ImportError:
        sys.exit("benchmark: CasADi is not installed; it is a benchmark-only dependency:\n    pip install casadi")
    return casadi


# ----------------------------------------------------------------------------
# The task and eectl's models of it


def load_task():
    """Robot, task options, the linearization with q2 passive and eectl's NumericModel of it."""
    sys.path.insert(0, str(REPO))  # the working tree's eectl, even if not installed
    from eectl.analysis.linearization import linearize
    from eectl.model.dynamics import derive
    from eectl.model.robot import load_robot
    from eectl.steering.model import NumericModel
    from eectl.steering.request import resolve_options

    robot = load_robot(ROBOT)
    options = resolve_options(robot)
    dyn = derive(robot)
    passive = tuple(robot.coordinates.index(x) for x in options.passive)
    lin = linearize(dyn, passive)
    model = NumericModel.build(lin, "caplygin", robot.ranges)
    return robot, options, lin, model


def energy(segments) -> float:
    """Integral of |u|^2 dt over piecewise-constant segments."""
    return float(sum(np.dot(s.u, s.u) * (s.t1 - s.t0) for s in segments))


# ----------------------------------------------------------------------------
# eectl


def run_eectl():
    """One `eectl steer` computation without the cache; (plan seconds, steer.json document)."""
    from eectl.pipeline import cached_steer

    result = cached_steer(ROBOT, use_cache=False)
    return result.timing["plan_s"], {**result.to_document(), "timing": dict(result.timing)}


# ----------------------------------------------------------------------------
# CasADi + IPOPT


class CasadiProblem:
    """The multiple-shooting NLP of the task, built once; ``solve()`` is what is timed."""

    def __init__(self, ca, lin, options, intervals: int, rk4_steps: int, horizon: float):
        import sympy

        t0 = time.perf_counter()
        dyn = lin.dynamics
        n, m = dyn.n, dyn.m
        a, b = list(lin.active), list(lin.passive)
        funcs = {"sin": ca.sin, "cos": ca.cos, "tan": ca.tan, "sqrt": ca.sqrt, "exp": ca.exp, "log": ca.log}
        args = list(dyn.q) + list(dyn.dq)
        f_expr = list(lin.f_tilde.xreplace(dyn.parameters))
        G_expr = lin.G_tilde.xreplace(dyn.parameters)
        f_num = sympy.lambdify(args, f_expr, modules=[funcs])
        G_num = sympy.lambdify(args, list(G_expr), modules=[funcs])
        self.source = [str(e) for e in G_expr]

        # reduced model (8)-(9): x = (q, q'), x' = (q', q''), q_a'' = u, q_b'' = f~ + G~ u
        x = ca.SX.sym("x", 2 * n)
        u = ca.SX.sym("u", m)
        xs = [x[i] for i in range(2 * n)]
        f_val, G_val = f_num(*xs), G_num(*xs)
        qdd = [None] * n
        for k, i in enumerate(a):
            qdd[i] = u[k]
        for r, i in enumerate(b):
            qdd[i] = f_val[r] + sum(G_val[r * m + k] * u[k] for k in range(m))
        ode = ca.Function("ode", [x, u], [ca.vertcat(x[n:], *qdd)])

        h = horizon / intervals / rk4_steps
        xk = ca.MX.sym("xk", 2 * n)
        uk = ca.MX.sym("uk", m)
        xe = xk
        for _ in range(rk4_steps):
            k1 = ode(xe, uk)
            k2 = ode(xe + h / 2 * k1, uk)
            k3 = ode(xe + h / 2 * k2, uk)
            k4 = ode(xe + h * k3, uk)
            xe = xe + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        step = ca.Function("step", [xk, uk], [xe])

        X = ca.MX.sym("X", 2 * n, intervals + 1)
        U = ca.MX.sym("U", m, intervals)
        dt = horizon / intervals
        x0 = np.concatenate([options.start, options.start_velocity])
        xd = np.concatenate([options.goal, np.zeros(n)])
        gaps = step.map(intervals)(X[:, :-1], U) - X[:, 1:]
        # start and goal as constraints g: detect_simple_bounds turns them into bounds on X
        g = ca.vertcat(X[:, 0] - x0, ca.vec(gaps), X[:, -1] - xd)
        objective = dt * ca.sumsqr(U)
        z = ca.vertcat(ca.vec(X), ca.vec(U))

        lbX = np.full((2 * n, intervals + 1), -np.inf)
        ubX = np.full((2 * n, intervals + 1), np.inf)
        q3 = dyn.q.index(lin.q_a[1])
        lbX[q3], ubX[q3] = -Q3_MAX, Q3_MAX
        U_max = np.array(options.max_accel, float)[:, None] * np.ones((m, intervals))
        self.lbx = np.concatenate([lbX.ravel(order="F"), (-U_max).ravel(order="F")])
        self.ubx = np.concatenate([ubX.ravel(order="F"), U_max.ravel(order="F")])
        self.lbg = self.ubg = np.zeros(g.shape[0])

        # initial guess: u = 0, states on the straight line from the start to the goal
        s = np.linspace(0.0, 1.0, intervals + 1)
        X0 = x0[:, None] * (1 - s) + xd[:, None] * s
        self.z0 = np.concatenate([X0.ravel(order="F"), np.zeros(m * intervals)])

        self.solver = ca.nlpsol(
            "ms",
            "ipopt",
            {"x": z, "f": objective, "g": g},
            {
                "expand": True,
                "detect_simple_bounds": True,
                "print_time": False,
                "ipopt": {"print_level": 0, "sb": "yes", "tol": 1e-10},
            },
        )
        self.n, self.m, self.intervals, self.dt, self.x0, self.xd = n, m, intervals, dt, x0, xd
        self.q3 = q3
        self.build_s = time.perf_counter() - t0

    def solve(self):
        """(wall seconds of solver(...), the solution z, IPOPT's stats)."""
        start = time.perf_counter()
        sol = self.solver(x0=self.z0, lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        wall = time.perf_counter() - start
        return wall, np.asarray(sol["x"]).ravel(), self.solver.stats()

    def unpack(self, z):
        k = 2 * self.n * (self.intervals + 1)
        X = z[:k].reshape((2 * self.n, self.intervals + 1), order="F")
        U = z[k:].reshape((self.m, self.intervals), order="F")
        return X, U

    def segments(self, U):
        from eectl.store.results import Segment

        return [
            Segment(i * self.dt, (i + 1) * self.dt, tuple(float(v) for v in U[:, i]), phase=2)
            for i in range(self.intervals)
        ]


# ----------------------------------------------------------------------------
# Report


def stats(values):
    return statistics.median(values), min(values), max(values)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=7, help="counted runs of each solver (default 7)")
    parser.add_argument("--intervals", type=int, default=100, help="CasADi shooting intervals N (default 100)")
    parser.add_argument("--rk4-steps", type=int, default=1, help="RK4 steps per interval (default 1)")
    args = parser.parse_args(argv)
    if args.runs < 1 or args.intervals < 1 or args.rk4_steps < 1:
        parser.error("--runs, --intervals and --rk4-steps must be >= 1")
    ca = need_casadi()

    robot, options, lin, model = load_task()
    horizon = options.cycle_time  # fixed, as in the paper: 4 delta = 8 s
    print(
        f"eectl steer benchmark: {ROBOT.relative_to(REPO)}, python {sys.version.split()[0]}, "
        f"casadi {ca.__version__}, {os.cpu_count()} CPUs, {args.runs} runs after 1 warm-up"
    )
    print(
        f"task: q = {list(options.start)}, q' = {list(options.start_velocity)} -> q = {list(options.goal)} "
        f"at rest, q_b = {', '.join(options.passive)}, T = {horizon:g} s fixed, |u_i| <= {list(options.max_accel)}"
    )

    problem = CasadiProblem(ca, lin, options, args.intervals, args.rk4_steps, horizon)
    print(
        f"CasADi: multiple shooting, N = {args.intervals}, RK4 x {args.rk4_steps} per interval, "
        f"|q3| <= {Q3_MAX}, min int |u|^2; G~ from eectl = {problem.source}; "
        f"NLP built in {problem.build_s:.2f} s (not counted)"
    )

    eectl_s, casadi_s, ratios = [], [], []
    for i in range(args.runs + 1):  # pair by pair, eectl then CasADi; the first pair is the warm-up
        plan_s, doc = run_eectl()
        solve_s, z, ipopt = problem.solve()
        if i:
            eectl_s.append(plan_s)
            casadi_s.append(solve_s)
            ratios.append(solve_s / plan_s)

    # eectl's plan, as steer.json reports it
    from eectl.steering.simulation import simulate
    from eectl.store.results import Segment

    e_segments = [Segment(s["t0"], s["t1"], tuple(s["u"]), s["phase"]) for s in doc["segments"]]
    e_error, e_force, e_energy = doc["final_error"], doc["max_force"], energy(e_segments)
    e_umax = max(abs(v) for s in e_segments for v in s.u)

    # CasADi's solution, run through the full model
    X, U = problem.unpack(z)
    c_segments = problem.segments(U)
    traj = simulate(model, options.start, options.start_velocity, c_segments, options.dt)
    goal = np.array(options.goal, float)
    c_error = float(np.linalg.norm(np.concatenate([traj.final_q - goal, traj.final_dq])))
    c_force, c_energy = traj.max_force, energy(c_segments)
    c_umax = float(np.abs(U).max())
    c_q3_nodes = float(np.abs(X[problem.q3]).max())
    c_q3_full = float(np.abs(traj.q[:, problem.q3]).max())
    c_gap = float(np.linalg.norm(X[:, -1] - problem.xd))
    status = ipopt["return_status"]

    e_med, c_med, r_med = stats(eectl_s), stats(casadi_s), stats(ratios)

    def verdict(ok):
        return "met" if ok else "NOT MET"

    rows = [
        ("plan time, eectl (timing.plan_s), s", e_med, "", ""),
        ("plan time, CasADi + IPOPT (solver(...)), s", c_med, "", ""),
        (
            "CasADi / eectl, per pair",
            r_med,
            ">= 10 x (aim 50)",
            verdict(r_med[0] >= SPEEDUP_MIN) + (" (aim met)" if r_med[0] >= SPEEDUP_AIM else " (aim not met)"),
        ),
    ]

    def fmt(x):
        return f"{x:.3g}" if abs(x) >= 1e3 or abs(x) < 1e-2 else f"{x:.4f}"

    width = max(len(r[0]) for r in rows)
    print()
    print(f"{'measure':<{width}}  {'median':>9}  {'min':>9}  {'max':>9}  {'target':<16} status")
    print("-" * (width + 66))
    for name, (med, lo, hi), target, st in rows:
        print(f"{name:<{width}}  {fmt(med):>9}  {fmt(lo):>9}  {fmt(hi):>9}  {target:<16} {st}")
    print(f"(ratio of the medians: {c_med[0] / e_med[0]:.1f})")

    print()
    print(f"{'on the full model (3), F from (7)':<36}  {'eectl':>10}  {'CasADi':>10}  target")
    print("-" * 76)
    print(
        f"{'terminal error |(q - q_d, q`)|':<36}  {e_error:>10.2e}  {c_error:>10.2e}  "
        f"<= 1e-9: eectl {verdict(e_error <= ERROR_MAX)}, CasADi {verdict(c_error <= ERROR_MAX)}"
    )
    print(f"{'peak force max |F|, N':<36}  {e_force:>10.4f}  {c_force:>10.4f}")
    print(f"{'input energy int |u|^2 dt':<36}  {e_energy:>10.4f}  {c_energy:>10.4f}")
    print(f"{'max |u_i|':<36}  {e_umax:>10.4f}  {c_umax:>10.4f}  <= 1")
    print(f"{'pieces of constant u':<36}  {len(e_segments):>10d}  {len(c_segments):>10d}")
    print()
    print(
        f"IPOPT: {status}, {ipopt.get('iter_count')} iterations; |q3| <= {Q3_MAX}: "
        f"max {c_q3_nodes:.4f} at the nodes, {c_q3_full:.4f} along the full-model motion; "
        f"goal gap at the last node {c_gap:.1e} (RK4 model)"
    )
    print(
        f"eectl: passive {doc['passive']}, form {doc['form']}, cycles U = "
        f"{[tuple(round(x, 6) for x in c['U']) for c in doc['cycles']]}; timing of the last run: "
        + ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in doc["timing"].items())
    )
    return 0 if status == "Solve_Succeeded" else 1


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python
"""Benchmark of `eectl analyze` on measured chains of n = 3..8 joints against a peer.

Run from anywhere::

    python benchmarks/bench_chains.py [--runs N] [--only chain4_vertical ...]

The chains are the robot files in ``benchmarks/chains/``: prismatic and revolute joints mixed,
measured-looking floats (masses, lengths, centres of mass, inertias), axis offsets, both planes.
For each chain, in turn (eectl, peer, eectl, peer, ...), as whole processes:

- eectl: ``eectl analyze CHAIN --no-cache --out TMP`` (a fresh, empty ``EECTL_CACHE_DIR``): the
  dynamics, every partition's linearization, forms, controllability and Brockett;
- the peer: sympy.physics.mechanics' ``LagrangesMethod`` forming the equations of motion
  (``form_lagranges_equations`` and the mass matrix) of the same chain, built from the same file
  with the kinematics of robot-format.md (``python benchmarks/bench_chains.py --peer CHAIN``).

It prints, per chain, the median (min-max) wall time of each and the median of the pairwise ratios
eectl / peer, next to the targets of issues 10 and 35 (eectl's whole analysis no slower than the
peer's equations of motion alone; n = 3 <= 3 s, 4 <= 6 s, 5 <= 15 s, 6 <= 40 s, 7 <= 50 s,
8 <= 60 s: the format's largest chain, 28 choices of q_b under the tip force).  A run that exceeds
``--timeout`` counts as that time and is marked ">".  Not a test: it is not collected by pytest.

eectl's modules are byte-compiled first, as Python does on a first run: the peer's sympy is
compiled in site-packages, while an editable install under PYTHONDONTWRITEBYTECODE=1 (as in CI)
would compile eectl's modules from source in every timed run (about 0.2 s).
"""

from __future__ import annotations

import argparse
import compileall
import os
import statistics
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
CHAINS = REPO / "benchmarks" / "chains"
TARGET_S = {3: 3.0, 4: 6.0, 5: 15.0, 6: 40.0, 7: 50.0, 8: 60.0}


def peer_equations_of_motion(path: Path) -> None:
    """sympy.physics.mechanics: the Lagrangian equations of motion of the chain in ``path``."""
    import sympy as sp
    import sympy.physics.mechanics as me

    robot = tomllib.loads(path.read_text())
    joints = robot["joints"]
    g = 9.81 if robot.get("plane") == "vertical" else 0.0
    q = me.dynamicsymbols(f"q1:{len(joints) + 1}")
    N = me.ReferenceFrame("N")
    O = me.Point("O")
    O.set_vel(N, 0)
    base = robot.get("base", [0.0, 0.0])
    joint = O.locatenew("J1", base[0] * N.x + base[1] * N.y)
    frame, bodies = N, []
    for i, (spec, qi) in enumerate(zip(joints, q), start=1):
        link, axis = spec["link"], spec.get("axis", 0.0)
        if spec["type"] == "revolute":
            frame = frame.orientnew(f"L{i}", "Axis", [qi + axis, frame.z])
            origin = joint
        else:  # slides along the direction axis of the previous link, keeps its orientation
            frame = frame.orientnew(f"L{i}", "Axis", [0, frame.z])
            origin = joint.locatenew(f"O{i}", qi * (sp.cos(axis) * frame.x + sp.sin(axis) * frame.y))
        com = origin.locatenew(f"G{i}", link.get("com", 0.0) * frame.x)
        com.set_vel(N, com.pos_from(O).dt(N))
        frame.set_ang_vel(N, frame.ang_vel_in(N))
        body = me.RigidBody(f"B{i}", com, frame, link["mass"], (me.inertia(frame, 0, 0, link.get("inertia", 0.0)), com))
        body.potential_energy = link["mass"] * g * com.pos_from(O).dot(N.y)
        bodies.append(body)
        joint = origin.locatenew(f"J{i + 1}", link.get("length", 0.0) * frame.x)
    method = me.LagrangesMethod(me.Lagrangian(N, *bodies), q)
    method.form_lagranges_equations()
    method.mass_matrix  # noqa: B018 -- part of the equations of motion


def timed(command, env, timeout):
    start = time.perf_counter()
    try:
        done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return timeout, False
    elapsed = time.perf_counter() - start
    if done.returncode == 1 and "time limit" in done.stderr:
        return elapsed, False  # eectl's own --time-limit stopped it
    if done.returncode != 0:
        raise SystemExit(f"failed: {' '.join(map(str, command))}\n{done.stderr[-2000:]}")
    return elapsed, True


def eectl_command() -> list[str]:
    beside = Path(sys.executable).parent / "eectl"
    return [str(beside)] if beside.is_file() else [sys.executable, "-m", "eectl"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="counted runs of each (default 3)")
    parser.add_argument("--timeout", type=float, default=600.0, help="seconds before a run is stopped")
    parser.add_argument("--only", nargs="*", help="chain names (file stems) to run")
    parser.add_argument("--peer", type=Path, help=argparse.SUPPRESS)  # internal: run the peer on one file
    args = parser.parse_args()
    if args.peer:
        peer_equations_of_motion(args.peer)
        return
    compileall.compile_dir(REPO / "eectl", quiet=1)
    chains = sorted(CHAINS.glob("*.toml"))
    if args.only:
        chains = [c for c in chains if c.stem in args.only]
    print(f"{'chain':<22} {'n':>2}  {'eectl s (min-max)':>22}  {'peer s (min-max)':>20}  {'ratio':>6}  target")
    for chain in chains:
        n = len(tomllib.loads(chain.read_text())["joints"])
        eectl_times, peer_times, ratios, complete = [], [], [], True
        for _ in range(args.runs):
            with tempfile.TemporaryDirectory() as tmp:
                env = {**os.environ, "EECTL_CACHE_DIR": str(Path(tmp) / "cache")}
                a, ok = timed(
                    [
                        *eectl_command(),
                        "analyze",
                        str(chain),
                        "--no-cache",
                        "--out",
                        str(Path(tmp) / "out"),
                        "--time-limit",
                        str(args.timeout),
                    ],
                    env,
                    args.timeout + 30,
                )
                complete &= ok
                b, _ = timed([sys.executable, __file__, "--peer", str(chain)], env, args.timeout)
            eectl_times.append(a)
            peer_times.append(b)
            ratios.append(a / b)
        mark = "" if complete else ">"
        span = lambda xs: f"{statistics.median(xs):.2f} ({min(xs):.2f}-{max(xs):.2f})"  # noqa: E731
        print(
            f"{chain.stem:<22} {n:>2}  {mark + span(eectl_times):>22}  {span(peer_times):>20}  "
            f"{statistics.median(ratios):>6.2f}  <= {TARGET_S[n]:g} s and <= 1x peer",
            flush=True,
        )


if __name__ == "__main__":
    main()

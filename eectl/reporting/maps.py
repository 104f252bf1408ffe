"""The numbers behind the report's figures, beyond the result documents: the controllability
maps over the configuration grid, and the arm's link points and end-effector path along the plan.

A stage of its own between the analysis and the report (cached like them, keyed on the robot
file, the grid and the trajectory), so that the report only renders.  It reads the form of each
partition from the `Analysis` instead of deciding it again; the maps need the linearization's
numeric functions, which analysis.json cannot hold, so it derives the model once more.
"""

from __future__ import annotations

import hashlib

import numpy as np
import sympy

from eectl.analysis.controllability import grid_maps, psi_matrix
from eectl.analysis.linearization import linearize
from eectl.defaults import GRID
from eectl.model.dynamics import derive
from eectl.model.numeric import lambdify
from eectl.model.robot import load_robot
from eectl.store.cache import Cache
from eectl.store.files import read_robot_bytes
from eectl.store.results import Analysis, SteerResult
from eectl.store.schema import FIGURE_DATA

#: Arm drawings of Fig. 7 per cycle side (the paper's figure shows about this many).
FRAMES_PER_SIDE = 4
#: Frames of the animation of the whole motion (HTML report), at most; coordinates to this many decimals.
ANIMATION_FRAMES, ANIMATION_DECIMALS = 200, 4


def cached_figure_data(path, analysis: Analysis, steer: SteerResult | None, use_cache=True) -> dict:
    """`figure_data`, from the cache when possible."""
    content = read_robot_bytes(path)
    digest = hashlib.sha256((steer.trajectory_csv if steer else "").encode()).hexdigest()
    cache = Cache(enabled=use_cache)
    key = cache.key("report-figures", content, {"trajectory": digest, "grid": GRID})
    data = cache.get(key, FIGURE_DATA)
    if data is None:
        data = figure_data(path, analysis, steer)
        cache.put(key, data)
    return data


def _nulls(values: np.ndarray) -> list:
    """An array as nested lists, JSON null where it is not finite."""
    return np.where(np.isfinite(values), values, None).tolist()


def figure_data(path, analysis: Analysis, steer: SteerResult | None) -> dict:
    """What the figures need beyond the results, as plain JSON data.

    ``units`` per coordinate; ``maps`` per partition (`grid_maps`, lists); ``sketch`` (the chain at
    one configuration, `sketch`; None for an explicit model); ``arm`` (frames of link points, the
    end-effector path and A'-E', and ``motion``: frames of the whole motion) when there is a plan.
    """
    robot = load_robot(path)
    dyn = derive(robot)
    if robot.joints is not None:
        units = {j.name: "m" if j.type == "prismatic" else "rad" for j in robot.joints}
    else:
        units = dict.fromkeys(robot.coordinates, "")
    maps = {}
    if dyn.n - dyn.m == 1:
        for part in analysis.admissible:
            lin = linearize(dyn, tuple(robot.coordinates.index(x) for x in part.passive))
            g = grid_maps(lin, psi_matrix(lin, part.form), GRID, robot.ranges)
            maps[",".join(part.passive)] = {
                "coordinates": list(g.coordinates),
                "axes": [a.tolist() for a in g.axes],
                "singular": g.singular.tolist(),
                "holds": {f"{j},{k}": v.tolist() for (j, k), v in g.holds.items()},
                "det_psi": None if g.det_psi is None else _nulls(g.det_psi),
                "psi": {f"{j},{k}": _nulls(v) for (j, k), v in g.psi.items()},
            }
    data = {"units": units, "maps": maps, "arm": None, "unit_xy": "m" if robot.joints is not None else ""}
    points = None
    if dyn.points:
        points = lambdify([sympy.Matrix([[sympy.sympify(x), sympy.sympify(y)] for x, y in dyn.points])], dyn.q)
        q0 = steer.start_q if steer else [lo + 0.6 * (hi - lo) for lo, hi in robot.ranges]
        data["sketch"] = sketch(robot, lambda q: np.asarray(points(*q)[0], dtype=float), q0)
    else:
        data["sketch"] = None
    if steer is None or dyn.tip is None:  # no plane to draw an explicit model's task of m != 2 in
        return data
    columns = steer.trajectory()
    q = np.column_stack([columns[x] for x in robot.coordinates])
    tip = lambdify([dyn.tip], dyn.q)
    path_xy = np.asarray(tip(*q.T)[0])[:, 0, :].T  # (k, 2)
    t = columns["t"]
    corners_t, frame_t = [], []
    for cycle in steer.cycles[:1]:  # Fig. 7 follows the first cycle, as in the paper
        delta = cycle.delta
        corners_t = [cycle.t0 + i * delta for i in range(5)]
        frame_t = [cycle.t0 + i * delta / FRAMES_PER_SIDE for i in range(4 * FRAMES_PER_SIDE + 1)]
    index = lambda times: [int(np.argmin(np.abs(t - x))) for x in times]  # noqa: E731
    frames = [np.asarray(points(*q[i])[0]).tolist() for i in index(frame_t)] if points else []
    shown = np.unique(np.linspace(0, len(t) - 1, min(len(t), ANIMATION_FRAMES)).round().astype(int))
    motion = {
        "t": np.round(t[shown], ANIMATION_DECIMALS).tolist(),
        "frames": [np.round(points(*q[i])[0], ANIMATION_DECIMALS).tolist() for i in shown] if points else [],
        "path": np.round(path_xy[shown], ANIMATION_DECIMALS).tolist(),
    }
    window = (corners_t[0], corners_t[-1]) if corners_t else (float(t[0]), float(t[-1]))
    keep = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    data["arm"] = {
        "frames": frames,
        "path": path_xy[keep].tolist(),
        "corners": path_xy[index(corners_t)].tolist() if corners_t else [],
        "motion": motion,
    }
    return data


def sketch(robot, points, q) -> dict:
    """The chain at the configuration ``q`` (the robot sketch, the paper's Figs. 1-2).

    ``points(q)``: base, link origins and tip, (n + 2, 2) (`eectl.model.dynamics` ``points``).  Per joint,
    ``direction`` is the unit vector along which q_i moves its link (prismatic: the slide, exact as
    the points are affine in q_i) or the direction of its link at q_i = 0 (revolute: the reference of
    the angle), or None when that link has no length.
    """
    q = np.asarray(q, dtype=float)
    at = points(q)
    directions = []
    for i, joint in enumerate(robot.joints):
        if joint.type == "prismatic":
            step = points(q + np.eye(len(q))[i])[i + 1] - at[i + 1]
        else:
            zero = points(np.where(np.arange(len(q)) == i, 0.0, q))
            ahead = [p - zero[i + 1] for p in zero[i + 2 :] if np.hypot(*(p - zero[i + 1])) > 1e-9]
            step = ahead[0] if ahead else None
        directions.append(None if step is None else (step / np.hypot(*step)).tolist())
    return {
        "q": q.tolist(),
        "points": at.tolist(),
        "joints": [_joint(robot, j) for j in robot.joints],
        "directions": directions,
    }


def _joint(robot, joint) -> dict:
    """A joint of the sketch; where the inputs act at joints, whether this one has a motor."""
    entry = {"name": joint.name, "type": joint.type}
    if robot.actuation.kind == "joints":
        entry["actuated"] = joint.name in robot.actuation.joints
    return entry

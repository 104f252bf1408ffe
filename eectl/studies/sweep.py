"""`eectl sweep`: the forms and the controllability tests over a grid of `[parameters]` values
(issue 15, part 5), the paper's "relate [the conditions] to the dynamic properties of the mechanism".

The dynamics are derived once with the swept parameters as symbols and compiled with them as
arguments; at each parameter point everything is numeric: for every choice of q_b, det (5) and
psi~ of (27) at rest over a configuration grid (`eectl.analysis.accessibility.psi_from_solves`, by solves
of (4)), hence the fraction of the grid where (26) holds (best pair) and, for m = 2, where Psi is
indefinite (the input-change test), and the form, from whether f~ and G~ change with q_b and
q_b' at seeded random states.  These are grid findings.  With ``exact``, every point is also
analysed as `analyze` does a robot file with those values (the forms of Sect. 3 and the verdicts of
Sect. 4, decided exactly), one `analyze` per point.  A swept name is a ``[parameters]`` entry or a
link value ``JOINT.FIELD`` (``q3.mass``; mass, inertia, length, com).  The points run on Dask.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import re
from collections.abc import Iterable
from dataclasses import dataclass, replace

import numpy as np
import sympy

from eectl.analysis.accessibility import psi_from_solves, solve_qbdd
from eectl.analysis.analyze import AnalysisOptions, analyze
from eectl.errors import OptionError
from eectl.model.dynamics import derive
from eectl.model.expressions import exact_number
from eectl.model.inertia import inertia_configurations, inertia_problem
from eectl.model.numeric import full_model, lambdify
from eectl.model.robot import (
    MAX_MAGNITUDE,
    MAX_MASS,
    MIN_MASS,
    coordinate_symbol,
    load_robot,
    swept_parameters,
)
from eectl.options import address, bounded, integer, real, shown, switch

#: Configuration grid points per coordinate the model depends on.
POINTS = 41
#: Largest number of parameter points.
MAX_POINTS = 100_000
#: |psi_jk| below this times the largest |psi_jk| at the same point counts as zero (central
#: differences are good to about 1e-10 of it); (5) is singular where |det| is below 1e-9 of the
#: product of its columns' norms (Hadamard's bound).
ZERO, SINGULAR = 1e-6, 1e-9
#: Random states of the form test, and the relative change that counts as a dependence.
STATES, DEPENDS = 8, 1e-8


#: Configurations evaluated at once when an explicit model's points are checked.
CHUNK = 2**16
#: The most values of one parameter, and the most parameters (the map is a curve or a plane).
MAX_VALUES, MAX_PARAMETERS = 10_000, 2
#: A swept name: a [parameters] entry or a link value JOINT.FIELD.
_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_]+)?")
#: LO and HI: ASCII digits, as a TOML float (Python's float() reads "1_0" as 10, and fullwidth digits).
_NUMBER = re.compile(r"[-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?")


def parse(text: str) -> tuple[str, float, float, int]:
    """``NAME=LO:HI:N`` -> (name, lo, hi, N): N values from LO to HI (N = 1: LO alone)."""
    m = re.fullmatch(rf"\s*({_NAME.pattern})\s*=\s*([^:]+):([^:]+):([0-9]+)\s*", text)
    if not m:
        raise OptionError("param", f"expected NAME=LO:HI:N (e.g. I2=0.05:2:40), got {shown(text)}")
    if not all(_NUMBER.fullmatch(x.strip()) for x in (m[2], m[3])):
        raise OptionError("param", f"{shown(text)}: LO and HI must be finite numbers")
    digits = m[4].lstrip("0") or "0"
    count = int(digits) if len(digits) <= 6 else MAX_VALUES + 1  # past Python's int() of 4300 digits too
    return _checked((m[1], float(m[2]), float(m[3]), count), "param", text)


def _spec(param) -> str:
    name, lo, hi, count = param
    return f"{name}={lo:g}:{hi:g}:{count}"


@dataclass(frozen=True)
class SweepModel:
    """What a worker needs (numbers and compiled code): B, h, J^T of (q, q', swept values)."""

    full: object  # eectl.model.numeric.Compiled
    n: int
    m: int
    partitions: tuple  # (names of q_b, active indices, passive indices)
    grid_coordinates: tuple  # indices of the coordinates the grid spans
    q: np.ndarray  # (n, P): the configuration grid
    ranges: tuple


LINK_FIELDS = ("mass", "inertia", "length", "com")


def with_link_parameters(robot, names):
    """``robot`` with every link value ``JOINT.FIELD`` of ``names`` made a parameter of its own
    (value as in the file), and the names as parameters (``q3.mass`` -> ``q3_mass``)."""
    joints, added, renamed = list(robot.joints or ()), [], []
    taken = {k for k, _ in robot.parameters} | set(robot.coordinates)
    for name in names:
        if "." not in name:
            renamed.append(name)
            continue
        joint, field = name.split(".")
        where = [i for i, j in enumerate(joints) if j.name == joint]
        if not where or field not in LINK_FIELDS:
            known = ", ".join(j.name for j in joints) or "none: an explicit model"
            raise OptionError(
                "param", f"{robot.path}: {name!r} is not JOINT.FIELD (joints {known}; fields {', '.join(LINK_FIELDS)})"
            )
        symbol = f"{joint}_{field}"
        while symbol in taken:
            symbol += "_"
        taken.add(symbol)
        link = joints[where[0]].link
        value = sympy.sympify(getattr(link, field)).xreplace(robot.parameter_values)
        joints[where[0]] = replace(joints[where[0]], link=replace(link, **{field: sympy.Symbol(symbol, real=True)}))
        added.append((symbol, value))
        renamed.append(symbol)
    if not added:
        return robot, tuple(names)
    digest = hashlib.sha256(f"{robot.content_hash} {names}".encode()).hexdigest()
    variant = replace(robot, joints=tuple(joints), parameters=robot.parameters + tuple(added), content_hash=digest)
    return variant, tuple(renamed)


def robot_at(robot, names, others, values):
    """``robot`` with the parameters ``names`` at ``values`` (read as a file reads numbers) and
    ``others`` (`eectl.model.robot.swept_parameters`) following them: one point of the sweep as a robot."""
    point = {sympy.Symbol(k, real=True): exact_number(float(v)) for k, v in zip(names, values)}
    parameters = tuple(
        (k, point.get(sympy.Symbol(k, real=True), others.get(sympy.Symbol(k, real=True), v)).xreplace(point))
        for k, v in robot.parameters
    )
    digest = hashlib.sha256(f"{robot.content_hash} {names}={values}".encode()).hexdigest()
    return replace(robot, parameters=parameters, content_hash=digest)


@dataclass(frozen=True)
class ExactTask:
    """What a worker needs to analyse one point exactly: the robot (sympy inside: an exact
    analysis is symbolic work), the swept names and the parameters that follow them."""

    robot: object
    names: tuple
    others: dict


def exact_point(task: ExactTask, values) -> list[dict]:
    """Every partition's form and verdicts of (26) and of the input change at one point, as
    `analyze` of a robot file with those values decides them (on a 41-point grid)."""
    doc = analyze(robot_at(task.robot, task.names, task.others, values), AnalysisOptions(grid=POINTS))
    out = []
    for part in doc["partitions"]:
        entry = {"passive": part["passive"], "admissible": part["admissible"]}
        if part["admissible"]:
            entry["form"] = part["form"]
            for key, test in (("condition26", "stlc"), ("input_change", "stlc_input_change")):
                found = part.get(test) or {}
                entry[key] = found.get("verdict") if found.get("available", True) else None
        out.append(entry)
    return out


def sweep_model(robot, names, points=POINTS) -> SweepModel:
    """The model of the sweep of ``names``, with a configuration grid of ``points`` per coordinate."""
    _check_names(robot, names)
    dyn = derive(robot, symbolic=True)
    swept = [sympy.Symbol(name, real=True) for name in names]
    values = swept_parameters(robot, names)  # d2 = "l2/2" follows a swept l2
    full = full_model(dyn, values, swept, transposed=True)
    n, m = dyn.n, dyn.m
    partitions = tuple(
        (tuple(robot.coordinates[i] for i in b), tuple(i for i in range(n) if i not in b), b)
        for b in itertools.combinations(range(n), n - m)
    )
    free = set().union(*(M.xreplace(values).free_symbols for M in (dyn.B, dyn.c + dyn.e, dyn.J)))
    index = tuple(i for i, q in enumerate(dyn.q) if q in free)
    axes = [np.linspace(*robot.ranges[i], points) for i in index]
    q = np.array([[(lo + hi) / 2] for lo, hi in robot.ranges]).repeat(points ** len(index), 1)
    for i, grid in zip(index, np.meshgrid(*axes, indexing="ij")):
        q[i] = grid.ravel()
    return SweepModel(full, n, m, partitions, index, q, tuple(robot.ranges))


def point(model: SweepModel, values) -> list[dict]:
    """Every partition's findings at one parameter point."""
    values = tuple(float(v) for v in values)

    def evaluate(q, dq):
        return model.full(*q, *dq, *values)

    out = []
    B, _, JT = evaluate(model.q, np.zeros_like(model.q))  # det (5) of every partition comes from these
    for names, active, passive in model.partitions:
        solve = lambda q, dq, u, a=active, b=passive: solve_qbdd(evaluate, a, b, q, dq, u)  # noqa: E731
        M = np.concatenate([JT, -B[:, list(passive)]], axis=1)
        det = np.linalg.det(np.moveaxis(M, -1, 0))
        norms = np.prod(np.linalg.norm(M, axis=0), axis=0)  # Hadamard's bound on |det|, per point
        regular = np.abs(det) > SINGULAR * np.where(norms > 0, norms, np.inf)  # (5) normalized
        entry = {"passive": list(names), "admissible": bool(regular.any()), "singular": 1 - float(regular.mean())}
        if regular.any():
            entry["form"] = _form(solve, model, passive, regular)
            entry.update(
                _conditions(
                    psi_from_solves(evaluate, model.n, model.m, active, passive, model.q[:, regular]), model.m, det.size
                )
            )
        out.append(entry)
    return out


def _form(solve, model, passive, regular) -> str:
    """caplygin (f~ = 0, no q_b), triangular (f~ and G~ free of q_b and q_b'), else general."""
    for seed in range(10):  # a draw that lands exactly on a singular point is drawn again
        try:
            return _form_at(solve, model, passive, regular, np.random.default_rng(seed))
        except np.linalg.LinAlgError:
            continue
    return "general"


def _form_at(solve, model, passive, regular, rng) -> str:
    n, m = model.n, model.m
    q = model.q[:, regular][:, rng.integers(0, int(regular.sum()), STATES)]
    dq = rng.uniform(-1, 1, (n, STATES))
    moved_q, moved_dq = q.copy(), dq.copy()
    for b in passive:
        lo, hi = model.ranges[b]
        moved_q[b] = rng.uniform(lo, hi, STATES)
        moved_dq[b] = rng.uniform(-1, 1, STATES)
    columns = [np.zeros((m, STATES))] + [np.eye(m)[:, [i]].repeat(STATES, 1) for i in range(m)]

    def fG(q, dq):
        f = solve(q, dq, columns[0])
        return f, [solve(q, np.zeros_like(dq), u) - solve(q, np.zeros_like(dq), columns[0]) for u in columns[1:]]

    (f, G), (f2, G2) = fG(q, dq), fG(moved_q, moved_dq)
    size = max(1.0, float(np.abs(f).max()), *(float(np.abs(g).max()) for g in G))
    moves = max(float(np.abs(f - f2).max()), *(float(np.abs(g - g2).max()) for g, g2 in zip(G, G2)))
    if moves > DEPENDS * size:
        return "general"
    return "caplygin" if float(np.abs(f).max()) <= DEPENDS * size else "triangular"


def _conditions(psi, m, total) -> dict:
    """Fractions of the grid where (26) holds (best ordered pair) and where Psi is indefinite (m = 2)."""
    if psi.shape[0] != 1:
        return {"condition26": None, "input_change": None, "note": "n - m > 1: see analyze"}
    if m == 1:
        return {"condition26": None, "input_change": None, "note": "one input: (26) pairs two inputs"}
    finite = np.isfinite(psi).all(axis=(0, 1))
    psi = psi[0][:, finite]  # (pairs, P): psi_jk for j <= k
    pairs = [(j, k) for j in range(m) for k in range(j, m)]
    value = {jk: psi[i] for i, jk in enumerate(pairs)}
    scale = np.abs(psi).max(axis=0)  # per point: psi has poles at the singular set
    zero = {jk: np.abs(v) <= ZERO * scale for jk, v in value.items()}
    best = max(
        ((j, k) for j in range(m) for k in range(m) if j != k),
        key=lambda jk: int(np.sum(zero[(jk[0], jk[0])] & ~zero[tuple(sorted(jk))])),
    )
    holds = int(np.sum(zero[(best[0], best[0])] & ~zero[tuple(sorted(best))]))
    out = {"condition26": holds / total, "pair": [best[0] + 1, best[1] + 1]}
    if m == 2:
        det = value[(0, 0)] * value[(1, 1)] - value[(0, 1)] ** 2
        out["input_change"] = int(np.sum(det < -ZERO * scale**2)) / total
    return out


def check(params, option="param") -> tuple[tuple[str, float, float, int], ...]:
    """``params`` as (name, lo, hi, N) of `parse`, each checked as `parse` checks its text (finite
    LO <= HI, 1 <= N <= `MAX_VALUES`); refuse a parameter swept twice, more than `MAX_PARAMETERS`
    parameters or more than `MAX_POINTS` points."""
    if isinstance(params, str | bytes) or not isinstance(params, Iterable):
        raise OptionError(option, f"expected (name, lo, hi, N) tuples, got {shown(params)}")
    params = tuple(_checked(p, option) for p in params)
    if len(params) > MAX_PARAMETERS:
        raise OptionError(option, f"{len(params)} parameters: at most {MAX_PARAMETERS} (sweep.svg maps one or two)")
    names = [p[0] for p in params]
    if len(set(names)) != len(names):
        raise OptionError(option, "a parameter is swept twice")
    if (points := math.prod(p[3] for p in params)) > MAX_POINTS:
        raise OptionError(option, f"{points} parameter points (at most {MAX_POINTS})")
    return params


def _checked(param, option, text=None) -> tuple[str, float, float, int]:
    """(name, lo, hi, N) checked: a swept name, finite LO <= HI, 1 <= N <= `MAX_VALUES` (``text``:
    what the user typed, for the message)."""
    if isinstance(param, str | bytes) or not isinstance(param, Iterable) or len(param := tuple(param)) != 4:
        raise OptionError(option, f"expected (name, lo, hi, N), got {shown(param)}")
    given = shown(param if text is None else text)
    name, lo, hi, count = param
    if not (isinstance(name, str) and _NAME.fullmatch(name)):
        raise OptionError(option, f"{given}: the name must be a [parameters] entry or JOINT.FIELD")
    try:
        lo, hi = (real(option, x, -math.inf, math.inf) for x in (lo, hi))
        count = integer(option, count, 1, MAX_VALUES)
    except OptionError:  # NaN, not a number or a count out of range: said as parse says it
        lo = hi = math.nan
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise OptionError(option, f"{given}: need finite LO <= HI and 1 <= N <= {MAX_VALUES}")
    return name, lo, hi, count


def _check_names(robot, names) -> None:
    known = dict(robot.parameters)
    for name in names:
        if name not in known:
            raise OptionError("param", f"{robot.path}: '{name}' is not in [parameters] ({', '.join(known) or 'none'})")


def check_points(robot, names, params) -> None:
    """Refuse, before any computation, parameters ``params`` whose grid leaves the robots eectl
    accepts: at every point, each value `eectl.model.robot.load_robot` checks in a file (a link's mass,
    inertia, length and COM, a joint's axis, gravity, the base, a [parameters] entry that follows
    the swept ones, an explicit B(q) positive definite with a finite task and potential) is
    evaluated with the point's values and checked as the file's is.  ``robot`` and ``names``:
    `with_link_parameters`.  The message names the parameters, the value and its bound."""
    _check_names(robot, names)
    swept = [sympy.Symbol(name, real=True) for name in names]
    values = swept_parameters(robot, names)
    grid = np.array(list(itertools.product(*(np.linspace(lo, hi, k) for _, lo, hi, k in params))), float)
    checks = [(key, expr, expr.xreplace(values), bounds) for key, expr, bounds in _checked_values(robot, values)]
    checks = [c for c in checks if c[2].free_symbols & set(swept)]
    if checks:
        found = _compiled([c[2] for c in checks], swept)(*grid.T)
        for (key, expr, swept_expr, bounds), value in zip(checks, found):
            _check_bounds(key, expr, swept_expr, np.broadcast_to(value, grid.shape[:1]), bounds, names, params, grid)
    if robot.explicit is not None:
        _check_explicit(robot, values, swept, names, params, grid)


def _checked_values(robot, values):
    """(key, expression, (lo, hi, what)) of every value of a file that `load_robot` bounds."""
    size = (-MAX_MAGNITUDE, MAX_MAGNITUDE, f"at most {MAX_MAGNITUDE:g} in size")
    for name, expr in values.items():
        yield f"parameters.{name}", expr, (-math.inf, math.inf, "a finite real number")
    yield "gravity", robot.gravity, (math.ulp(0.0), 1e3, "positive and at most 1000")
    for i, x in enumerate(robot.base, 1):
        yield f"base[{i}]", x, size
    for i, joint in enumerate(robot.joints or (), 1):
        link = f"joints[{i}].link"
        yield f"joints[{i}].axis", joint.axis, size
        yield f"{link}.mass", joint.link.mass, (MIN_MASS, MAX_MASS, f"positive, in [{MIN_MASS:g}, {MAX_MASS:g}] kg")
        yield f"{link}.inertia", joint.link.inertia, (0, MAX_MAGNITUDE, f"non-negative, at most {MAX_MAGNITUDE:g}")
        yield f"{link}.length", joint.link.length, size
        yield f"{link}.com", joint.link.com, size


def _compiled(exprs, symbols):
    """``exprs`` as a numpy function of ``symbols``, quiet where a value is not finite (NaN, inf:
    refused by the caller)."""
    compiled = lambdify(list(exprs), list(symbols))

    def evaluate(*columns):
        with np.errstate(all="ignore"):
            return compiled(*columns)

    return evaluate


def _check_bounds(key, expr, swept_expr, value, bounds, names, params, grid) -> None:
    """Refuse the first point where ``value`` (of ``key``: ``expr`` of the file, ``swept_expr`` in
    the swept parameters) is not finite or outside ``bounds``."""
    lo, hi, what = bounds
    bad = ~np.isfinite(value) | (value < lo) | (value > hi)
    if not bad.any():
        return
    i = int(np.argmax(bad))
    used = [j for j, name in enumerate(names) if sympy.Symbol(name, real=True) in swept_expr.free_symbols]
    given = [p[0] for p in params]
    if len(used) == 1 and swept_expr == sympy.Symbol(names[used[0]], real=True):  # the swept value itself
        j, low = used[0], not value[i] > hi
        label = given[j] if "." in given[j] else f"{key} ({given[j]})"
        end = f"the range goes {'down' if low else 'up'} to {params[j][1 if low else 2]:g}"
    else:
        label = f"{key} = {str(expr)[:60]}" + (f" = {str(swept_expr)[:60]}" if swept_expr != expr else "")
        at = ", ".join(f"{given[j]} = {grid[i, j]:g}" for j in range(len(given)))
        end = f"it is {value[i]:.3g} at {at}"
    raise OptionError("param", f"{', '.join(_spec(params[j]) for j in used)}: {label} must be {what}; {end}")


def _check_explicit(robot, values, swept, names, params, grid) -> None:
    """An explicit model's B(q) positive definite, its task and potential finite, at every point,
    on the configurations `load_robot` checks a file's on."""
    model = robot.explicit
    B = sympy.ImmutableMatrix(model.inertia.xreplace(values))
    rest = sympy.Matrix([*model.task, model.potential]).xreplace(values)
    if not (B.free_symbols | rest.free_symbols) & set(swept):
        return
    q = inertia_configurations(B, model.coordinates, model.ranges)
    evaluate = _compiled([B, rest], [coordinate_symbol(c) for c in model.coordinates] + swept)
    step = max(1, CHUNK // len(q))
    for start in range(0, len(grid), step):
        points = grid[start : start + step]
        # every configuration at every point of this chunk: the point's values repeated for them
        columns = [*np.tile(q.T, len(points)), *np.repeat(points, len(q), axis=0).T]
        matrices, others = evaluate(*columns)
        matrices = np.moveaxis(np.broadcast_to(matrices, (*B.shape, len(points) * len(q))), -1, 0)
        others = np.broadcast_to(others, (*rest.shape, len(points) * len(q)))
        if inertia_problem(matrices, np.tile(q, (len(points), 1))) is None and np.isfinite(others).all():
            continue  # every point of the chunk passes; else find the first that does not
        for i, point in enumerate(points):
            at = slice(i * len(q), (i + 1) * len(q))
            key, problem = "explicit.inertia", inertia_problem(matrices[at], q)
            if problem is None and not np.isfinite(others[..., at]).all():
                key, problem = "explicit.task or explicit.potential", "not finite at a checked configuration"
            if problem:
                shown = ", ".join(f"{p[0]} = {x:g}" for p, x in zip(params, point))
                raise OptionError("param", f"{', '.join(_spec(p) for p in params)}: at {shown}, {key}: {problem}")


def sweep(path, params, *, exact=False, scheduler=None, workers=2, progress=lambda message, done=None: None) -> dict:
    """The sweep.json document of ``params`` [(name, lo, hi, N)]; ``exact``: each point analysed too."""
    # Dask: when the study runs, not when its options are checked
    from eectl.studies import cluster

    params = check(params)
    exact = switch("exact", exact)
    on = {
        "scheduler": None if scheduler is None else address("scheduler", scheduler),
        "workers": bounded("workers", workers),
        "progress": progress,
    }
    given = [p[0] for p in params]
    from_file = load_robot(path)
    robot, names = with_link_parameters(from_file, given)
    check_points(robot, names, params)
    axes = [np.linspace(lo, hi, count) for _, lo, hi, count in params]
    cluster.check(on["scheduler"])  # one that cannot be used is refused before anything is derived
    progress(f"deriving the dynamics of {robot.name} with {', '.join(given)} as symbols")
    model = sweep_model(robot, names)
    points = [tuple(float(x) for x in p) for p in itertools.product(*axes)]
    results = cluster.run(point, model, points, label="parameter points", **on)
    if exact:
        task = ExactTask(robot, names, swept_parameters(robot, names))
        for found, decided in zip(results, cluster.run(exact_point, task, points, label="exact analyses", **on)):
            for entry, exact_entry in zip(found, decided):
                entry["exact"] = {k: v for k, v in exact_entry.items() if k != "passive"}
    return {
        "robot": robot.name,
        "content_hash": from_file.content_hash,
        "parameters": [{"name": n, "values": a.tolist()} for n, a in zip(given, axes)],
        "exact": bool(exact),
        "configuration_grid": {
            "coordinates": [robot.coordinates[i] for i in model.grid_coordinates],
            "points_per_coordinate": POINTS,
        },
        "tolerances": {"psi_zero": ZERO, "singular": SINGULAR, "form_dependence": DEPENDS},
        "points": [{"values": list(p), "partitions": r} for p, r in zip(points, results)],
    }

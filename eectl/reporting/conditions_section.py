"""The report's "What changes the structure" (issue 36): the parameter conditions of every choice
of q_b (`eectl.analysis.conditions`), grouped by equation, and a map of the parameter line or
plane of the conditions in one or two parameters.

`eectl report` computes the conditions (it analyses with ``conditions=True``) for a robot file with
``[parameters]`` (`asks_conditions`): those name the design choices.  Without them the conditions
would be written in every link field (``q3.mass``, ...), a larger computation; the section then
says so, and ``eectl analyze --conditions`` gives them.

A map is `eectl sweep`'s numeric analysis (`eectl.studies.sweep.point`) at `LINE_VALUES` values
of one parameter or `PLANE_VALUES` of each of two, the others at the file's values (those the file
defines from them following them, as in a sweep), on a configuration grid of `MAP_GRID` points per
coordinate: every choice of q_b coloured by its form and by the share of that grid where (26)
holds.  Every condition is drawn on it exactly (its zero set there), and the same numeric analysis
is made at points on each, so that the map shows the decision change there.  Its numbers are
cached with the report's figures.
"""

from __future__ import annotations

import hashlib
import itertools
import json

import contourpy
import numpy as np
import sympy
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from eectl.analysis.forked import forked_map, workers
from eectl.errors import EectlError, OptionError
from eectl.model.numeric import lambdify
from eectl.model.robot import load_robot, read_toml, swept_parameters
from eectl.reporting.figure_set import Plot
from eectl.reporting.figures import drawn, legend_below, new_figure, svg_and_pdf
from eectl.reporting.typeset import FOLD
from eectl.store.cache import Cache
from eectl.store.files import read_robot_bytes
from eectl.store.results import Analysis
from eectl.store.schema import NAME, NUMBERS, TEXT, AnyOf, Const, Json, List
from eectl.studies.sweep import check_points, point, sweep_model, with_link_parameters

#: Values per parameter of a map of one parameter (a line) and of two (a plane), and configuration
#: points per coordinate of its (26) shares: a point of a plane costs about 20 ms (the PRR's).
LINE_VALUES, PLANE_VALUES, MAP_GRID = 15, 11, 15
#: Samples per axis of the grid on which a curve of two parameters is traced.
CURVE_SAMPLES = 121
#: How far from the file's value (times its size) a map's range reaches for a condition's root.
REACH = 3.0
#: Points of each condition at which the map's analysis is made (on the curve).
ON_CURVE = 3
#: The forms, each with its colours: (26) on at least half of the regular grid, on less, not tested.
_SHADES = {
    "caplygin": ("#1f5fa8", "#a9c8ec", "#5d93d3"),
    "triangular": ("#2a7f3a", "#b2dfb8", "#62b26f"),
    "general": ("#b35806", "#fdd0a2", "#f1963f"),
}
NOT_ADMISSIBLE = "not admissible"

#: Polynomials of at most this many characters are written in the table; longer ones are named
#: P_k there and typeset once, those longer than `typeset.FOLD` folded as text (the PRR's 27
#: polynomials, each typeset wherever it occurs, made 3.4 MB of the page and 40 s of WeasyPrint's
#: time; its three longest, typeset once, 470 kB and 2.3 s of typesetting).
INLINE = 12
#: Why a report has no conditions: the robot file names no design parameters.
NO_PARAMETERS = (
    "The robot file has no [parameters]: the report computes the parameter conditions of the files "
    "that name their design parameters. eectl analyze --conditions gives them for this file, in its "
    "link fields (q3.mass, q3.inertia, ...)."
)

MAPS_SCHEMA = List(
    {
        "name": TEXT,
        "parameters": List(NAME),
        "file": NUMBERS,
        "axes": List(NUMBERS),
        "passive": List(List(NAME)),
        "grid": List(List(TEXT)),
        "curves": List(
            {
                "restricted": TEXT,
                "equations": List(TEXT),
                "lines": Json(),
                "points": Json(),
                "samples": Json(),
                "found": List(List(TEXT)),
            }
        ),
        "skipped": AnyOf(Const(None), TEXT),
    }
)


def asks_conditions(path) -> bool:
    """Whether the report computes the parameter conditions of the robot file ``path``: when it
    has ``[parameters]`` (a bad file: False, its analysis says what is wrong)."""
    try:
        return bool(read_toml(path).get("parameters"))
    except EectlError:
        return False


def section(path, analysis: Analysis, use_cache=True, progress=lambda message, done=None: None) -> dict:
    """The section's data: ``reason`` when the conditions were not computed, else per partition
    its conditions grouped by equation (`grouped`), the ``polynomials`` they are written with
    (`named`), their ``methods`` and the ``maps`` (`condition_maps`, cached)."""
    if any(p.parameter_conditions is None for p in analysis.partitions):
        return {
            "reason": NO_PARAMETERS,
            "parameters": [],
            "partitions": [],
            "polynomials": {},
            "methods": [],
            "maps": [],
        }
    progress("the maps of the parameter conditions")
    conditions = [c for p in analysis.partitions for c in p.parameter_conditions]
    partitions = [grouped(p) for p in analysis.partitions]
    return {
        "reason": None,
        "parameters": list(analysis.document["condition_parameters"]),
        "partitions": partitions,
        "polynomials": named(side for p in partitions for row in p["rows"] for side in row["sides"]),
        "methods": list(dict.fromkeys(c.method for c in conditions)),
        "maps": cached_maps(path, analysis, use_cache),
    }


def named(polynomials) -> dict:
    """Each polynomial once, by its text: ``name`` ``P_k`` (k in the order of first appearance) and
    ``typeset`` (once, in the section's list; folded as text where it is longer than `typeset.FOLD`
    characters), or a name None where it is short enough to be written in place (at most `INLINE`
    characters)."""
    out, k = {}, 0
    for text in polynomials:
        if text not in out:
            k += len(text) > INLINE
            out[text] = {"name": f"P_{k}" if len(text) > INLINE else None, "typeset": len(text) <= FOLD}
    return out


def plots(data: dict) -> dict:
    """The drawn maps of `section`'s ``data``, by name (`eectl.reporting.figure_set.Plot`)."""
    return {
        m["name"]: Plot(*svg_and_pdf(condition_map(m), m["name"]), caption(m)) for m in data["maps"] if not m["skipped"]
    }


def grouped(partition) -> dict:
    """One choice of q_b: ``rows``, one per equation (the conditions on it, each decision with
    what changes there), and the ``methods`` and ``excluded`` factors of its conditions, once each."""
    rows = {}
    for c in partition.parameter_conditions:
        sides = [e.removesuffix(" = 0") for e in c.equation.split(" and ")] if c.equation else []
        row = rows.setdefault((c.equation, c.holds_at_file), {"sides": sides, "on_file": c.holds_at_file})
        change = c.effect.removeprefix("on it, ").removeprefix("the file's values lie on it; off it, ")
        row.setdefault("changes", []).append({"decision": c.decision, "change": change})
    return {
        "passive": list(partition.passive),
        "rows": list(rows.values()),
        "excluded": list(dict.fromkeys(x for c in partition.parameter_conditions for x in c.excluded_factors)),
    }


def cached_maps(path, analysis: Analysis, use_cache=True) -> list[dict]:
    """`condition_maps`, from the cache when possible (keyed on the file and its conditions)."""
    conditions = [[c.equation for c in p.parameter_conditions] for p in analysis.partitions]
    digest = hashlib.sha256(json.dumps(conditions).encode()).hexdigest()
    cache = Cache(enabled=use_cache)
    options = {"conditions": digest, "values": [LINE_VALUES, PLANE_VALUES], "grid": MAP_GRID, "on": ON_CURVE}
    options |= {"curve": CURVE_SAMPLES, "reach": REACH}
    key = cache.key("report-figures", read_robot_bytes(path), options)
    maps = cache.get(key, MAPS_SCHEMA)
    if maps is None:
        maps = condition_maps(path, analysis)
        cache.put(key, maps)
    return maps


# ---------------------------------------------------------------------------- the maps


def condition_maps(path, analysis: Analysis) -> list[dict]:
    """A map per set of one or two parameters that a condition is written in (a parameter of
    its own goes on the plane of a pair that has it), in the order of the parameters.

    Each: ``parameters``, their ``file`` values and the map's ``axes``; ``passive`` (the choices of
    q_b) and ``grid``, per point of the axes' product its kind per choice (`kind`); ``curves``: every
    condition with the other parameters at the file's values (those the file defines from the map's
    parameters following them, as in `eectl sweep`) that leaves a curve or points there, as
    ``restricted`` (its equations so), the ``equations`` it comes from, its ``lines`` (polylines),
    ``points`` (the zeros of a system, or of one parameter), and the ``samples`` on it with what was
    ``found`` there; ``skipped``: why a map could not be computed (its range leaves the robots
    eectl accepts).
    """
    names = list(analysis.document["condition_parameters"])
    symbols = {n: sympy.Symbol(n, real=True) for n in names}
    equations = {}  # equation text -> its polynomials
    for p in analysis.partitions:
        for c in p.parameter_conditions:
            if c.equation and c.equation not in equations:
                equations[c.equation] = [
                    sympy.sympify(e.removesuffix(" = 0"), locals=symbols) for e in c.equation.split(" and ")
                ]
    used = [sorted({str(s) for f in fs for s in f.free_symbols}, key=names.index) for fs in equations.values()]
    pairs = sorted({tuple(u) for u in used if len(u) == 2}, key=lambda u: [names.index(n) for n in u])
    singles = {u[0] for u in used if len(u) == 1 and not any(u[0] in p for p in pairs)}
    planes = pairs + [(n,) for n in sorted(singles, key=names.index)]
    if not planes:
        return []
    robot = load_robot(path)
    return [_map(robot, plane, equations, symbols) for plane in planes]


def restricted(equations: dict, others: dict) -> dict:
    """Each system of ``equations`` (text -> polynomials) with ``others`` (symbol -> value or
    expression) put in, each equation as the product of its distinct irreducible factors (the
    same zeros), by its text: ``{text: [polynomials, the texts it comes from]}``; a system that a
    nonzero constant makes impossible, or that every point satisfies, is left out."""
    out = {}
    for text, polys in equations.items():
        found = {_radical(sympy.expand(f.xreplace(others))) for f in polys}
        found.discard(sympy.S.Zero)
        if not found or any(f.is_number for f in found):
            continue
        found = sorted(found, key=str)
        out.setdefault(" and ".join(f"{f} = 0" for f in found), [found, []])[1].append(text)
    return out


def _radical(f):
    """The product of the distinct irreducible factors of the polynomial ``f`` (0 and 1 as they are)."""
    if f.is_number:
        return sympy.S.Zero if f == 0 else sympy.S.One
    _, factors = sympy.factor_list(f)
    g = sympy.Mul(*(h for h, _ in factors))
    return -g if g.could_extract_minus_sign() else g


def _map(robot, plane, equations, symbols) -> dict:
    """The map of the parameters ``plane`` with the conditions ``equations`` (text -> polynomials)
    restricted to it (`restricted`); where its range leaves the robots eectl accepts, the range of
    half the file's values on either side of them, else ``skipped``."""
    values = dict(robot.parameters)
    axis_symbols = [symbols[n] for n in plane]
    file = [float(values[n]) for n in plane]
    variant, swept = with_link_parameters(robot, list(plane))
    systems = restricted(equations, swept_parameters(variant, swept))
    wide = []
    for i, s in enumerate(axis_symbols):
        through = {t: values[str(t)] for t in axis_symbols if t != s}  # the line through the file's point
        roots = [r for polys, _ in systems.values() for f in polys for r in _real_roots(f.xreplace(through), s)]
        wide.append(_axis(file[i], roots, plane[i] in _positive(robot)))
    narrow = [(v - abs(v) / 2, v + abs(v) / 2) if v else (-0.5, 0.5) for v in file]
    count = LINE_VALUES if len(plane) == 1 else PLANE_VALUES
    out = {"name": "conditions_" + "_".join(plane), "parameters": list(plane), "file": file, "passive": []}
    for ranges in (wide, narrow):
        axes = [np.linspace(lo, hi, count) for lo, hi in ranges]
        out |= {"axes": [a.tolist() for a in axes], "grid": [], "curves": [], "skipped": None}
        try:
            check_points(variant, swept, tuple((n, lo, hi, count) for n, (lo, hi) in zip(plane, ranges)))
            break
        except OptionError as why:
            out["skipped"] = str(why)
    if out["skipped"]:
        return out
    model = sweep_model(variant, swept, MAP_GRID)
    curves = {}  # by what is drawn: systems with the same zeros here are one curve
    for key, (polys, texts) in systems.items():
        c = _curve(polys, axis_symbols, ranges)
        if c["lines"] or c["points"]:
            same = curves.setdefault(json.dumps([c["lines"], c["points"]]), c | {"restricted": key, "equations": []})
            same["equations"] += texts
            same["restricted"] = min(same["restricted"], key, key=len)
    grid = [tuple(v) for v in itertools.product(*axes)]
    samples = list(dict.fromkeys(tuple(s) for c in curves.values() for s in c["samples"]))
    found = dict(zip(grid + samples, _findings(model, grid + samples)))
    out["passive"] = [list(names) for names, _, _ in model.partitions]
    out["grid"] = [found[v] for v in grid]
    for c in curves.values():
        c["found"] = [found[tuple(s)] for s in c["samples"]]
    return out | {"curves": list(curves.values())}


def _positive(robot) -> set[str]:
    """The parameters that are a link's mass (the map keeps them positive)."""
    return {str(j.link.mass) for j in robot.joints or ()}


def _axis(value: float, roots: list[float], positive: bool) -> tuple[float, float]:
    """A range holding the file's ``value`` and the ``roots`` of the conditions along this
    parameter on its side of 0 and within `REACH` times its size of it, a quarter of its span
    beyond them; not below 0 for a value >= 0 (above 0 for a mass)."""
    size = abs(value) or 1.0
    roots = [r for r in roots if abs(r - value) <= REACH * size and r * value >= 0]
    lo, hi = min(value, *roots), max(value, *roots)
    pad = 0.25 * (max(hi - lo, abs(value)) or 1.0)
    if positive:
        return max(lo - pad, value / 10), hi + pad
    return (max(lo - pad, 0.0) if value >= 0 else lo - pad), (min(hi + pad, 0.0) if value < 0 else hi + pad)


def _real_roots(f, x) -> list[float]:
    """The real roots of the polynomial ``f`` in ``x`` alone (none if it has other symbols or is constant)."""
    if f.free_symbols != {x}:
        return []
    return [float(r) for r in sympy.Poly(f, x).real_roots()]


def _curve(polys, symbols, ranges) -> dict:
    """One equation on the map: ``lines`` where it is one polynomial in two parameters (traced on
    a `CURVE_SAMPLES` grid, the zero contour), else the ``points`` of its real zeros (each a line
    across the other axis where the plane has two parameters and the zero fixes one); up to
    `ON_CURVE` ``samples`` exactly on it."""
    used = [s for s in symbols if any(s in f.free_symbols for f in polys)]
    lines, points, samples = [], [], []
    inside = lambda i, x: ranges[i][0] <= x <= ranges[i][1]  # noqa: E731
    if len(polys) == 1 and len(used) == 2:
        lines = _contour(polys[0], symbols, ranges)
        samples = _on(polys[0], symbols, ranges)
    else:
        for solution in sympy.solve(polys, used, dict=True):
            if len(solution) != len(used) or not all(v.is_real for v in solution.values()):
                continue  # a complex zero, or a family the system leaves free
            at = {s: float(v) for s, v in solution.items()}
            if not all(inside(symbols.index(s), x) for s, x in at.items()):
                continue
            if len(used) == len(symbols):
                points.append([at[s] for s in symbols])
                samples.append(points[-1])
            else:  # one parameter fixed, the other free: a line across the plane
                ((fixed, x),) = at.items()
                other = 1 - symbols.index(fixed)
                span = np.linspace(*ranges[other], ON_CURVE + 2)[1:-1]
                lines.append([[x, y] if other == 1 else [y, x] for y in ranges[other]])
                samples += [[x, y] if other == 1 else [y, x] for y in span]
    return {"lines": lines, "points": points, "samples": samples[:ON_CURVE]}


def _contour(f, symbols, ranges) -> list:
    """The zero set of ``f`` over the plane, as polylines (contourpy, linear interpolation)."""
    x, y = (np.linspace(lo, hi, CURVE_SAMPLES) for lo, hi in ranges)
    X, Y = np.meshgrid(x, y)
    Z = np.broadcast_to(lambdify([f], list(symbols))(X, Y)[0], X.shape)
    return [line.tolist() for line in contourpy.contour_generator(X, Y, Z).lines(0.0)]


def _on(f, symbols, ranges) -> list:
    """Up to `ON_CURVE` points exactly on f = 0: at evenly spaced values of the first parameter,
    the real roots in the second inside its range (the second's values where there are none)."""
    found = []
    for first, second in ((0, 1), (1, 0)):
        for v in np.linspace(*ranges[first], ON_CURVE + 2)[1:-1]:
            g = f.xreplace({symbols[first]: sympy.Float(v)})
            for r in _real_roots(g, symbols[second]) if g.free_symbols else []:
                if ranges[second][0] <= r <= ranges[second][1]:
                    found.append([v, r] if first == 0 else [r, v])
                    break
        if found:
            return found
    return found


def _findings(model, points) -> list[list[str]]:
    """`kind` of every choice of q_b at each parameter point, in forked workers where cores are free."""
    processes = workers(len(points))
    chunks = [points[i::processes] for i in range(processes)]

    def run(i):
        return [[kind(entry) for entry in point(model, values)] for values in chunks[i]]

    done = forked_map(run, range(processes), processes)[0] if processes > 1 else [run(0)]
    out = [None] * len(points)
    for i, chunk in enumerate(done):
        out[i::processes] = chunk
    return out


def kind(entry: dict) -> str:
    """What a map shows of one choice of q_b at one point (`eectl.studies.sweep.point`'s entry): not
    admissible, or its form and whether (26) holds on at least half of the regular grid."""
    if not entry["admissible"]:
        return NOT_ADMISSIBLE
    share = entry.get("condition26")
    if share is None:
        return entry["form"]
    regular = 1.0 - entry["singular"]
    return f"{entry['form']}, (26) on {'most' if share >= regular / 2 else 'little'} of the grid"


def _colour(name: str) -> str:
    if name == NOT_ADMISSIBLE:
        return "#9e9e9e"
    form, _, rest = name.partition(", ")
    return _SHADES[form][0 if "most" in rest else 1 if "little" in rest else 2]


def _kinds(data) -> list[str]:
    """Every kind the map shows, in a fixed order (forms as in `_SHADES`, then not admissible)."""
    seen = {k for row in data["grid"] for k in row} | {k for c in data["curves"] for row in c["found"] for k in row}
    order = [
        f"{form}{suffix}"
        for form in _SHADES
        for suffix in (", (26) on most of the grid", ", (26) on little of the grid", "")
    ]
    return [k for k in [*order, NOT_ADMISSIBLE] if k in seen]


@drawn
def condition_map(data: dict) -> Figure:
    """The map of `condition_maps`: per choice of q_b, the kinds over the parameter line (a row of
    cells) or plane (a panel); the conditions in black, the points analysed on them as circles
    coloured by what was found there, the file's values as a star."""
    kinds = _kinds(data)
    index = {k: i for i, k in enumerate(kinds)}
    cmap = ListedColormap([_colour(k) for k in kinds])
    grid = np.array([[index[k] for k in row] for row in data["grid"]], dtype=float)
    axes_values = [np.array(a) for a in data["axes"]]
    parts = [f"q_b = ({', '.join(p)})" for p in data["passive"]]
    style = {"cmap": cmap, "vmin": -0.5, "vmax": len(kinds) - 0.5, "shading": "nearest", "rasterized": True}
    on = {"marker": "o", "s": 36, "edgecolors": "black", "linewidths": 0.8, "zorder": 4}
    star = {"marker": "*", "s": 120, "color": "white", "edgecolors": "black", "linewidths": 0.8, "zorder": 5}
    if len(data["parameters"]) == 1:
        fig, axes = new_figure(height=1.2 + 0.35 * len(parts))
        ax = axes[0, 0]
        rows = np.arange(len(parts))
        ax.pcolormesh(axes_values[0], rows, grid.T, **style)
        for c in data["curves"]:
            for (x,) in c["points"]:
                ax.axvline(x, color="black", linewidth=1.2)
            for (x,), found in zip(c["samples"], c["found"]):
                ax.scatter([x] * len(rows), rows, c=[_colour(k) for k in found], **on)
        ax.scatter([data["file"][0]] * len(rows), rows, **star)
        ax.set_yticks(rows, parts)
        ax.set_xlabel(data["parameters"][0])
    else:
        fig, axes = new_figure(height=2.9, cols=len(parts))
        shape = tuple(len(a) for a in axes_values)
        for i, name in enumerate(parts):
            ax = axes[0, i]
            ax.pcolormesh(*axes_values, grid[:, i].reshape(shape).T, **style)
            for c in data["curves"]:
                for line in c["lines"]:
                    ax.plot(*np.array(line).T, color="black", linewidth=1.2)
                for x, y in c["points"]:
                    ax.plot(x, y, "s", color="black", markersize=5)
                if c["samples"]:
                    ax.scatter(*np.array(c["samples"]).T, c=[_colour(k[i]) for k in c["found"]], **on)
            ax.scatter(*data["file"], **star)
            ax.set_title(name)
            ax.set_xlabel(data["parameters"][0])
            ax.set_ylabel(data["parameters"][1] if i == 0 else "")
    handles = [Patch(color=_colour(k), label=k) for k in kinds]
    handles += [
        Line2D([], [], color="black", label="the conditions (exact)"),
        Line2D([], [], linestyle="", marker="o", markerfacecolor="white", markeredgecolor="black", label="on them"),
        Line2D([], [], linestyle="", marker="*", markersize=10, color="white", markeredgecolor="black", label="file"),
    ]
    legend_below(fig, handles=handles, ncol=2)
    return fig


def caption(data: dict) -> str:
    """The caption of a map: what it shows, how it was computed, the equations drawn."""
    names = " and ".join(data["parameters"])
    where = ", ".join(f"{n} from {a[0]:.3g} to {a[-1]:.3g}" for n, a in zip(data["parameters"], data["axes"]))
    drawn_ = "; ".join(c["restricted"] for c in data["curves"]) or "none in these ranges"
    return (
        f"What changes with {names} ({where}; the other parameters at the file's values): for each choice of "
        f"q_b at {len(data['axes'][0])} values per parameter, its form (decided numerically from f̃ and G̃ at sampled "
        f"states) and whether (26) holds on at least half (dark) or less (light) of a {MAP_GRID}-point grid "
        "per coordinate, as eectl sweep computes them; grey: not admissible. In black the conditions with "
        f"the other parameters so (exact): {drawn_}; the circles on them are coloured by the same analysis "
        "made there, the star is the file's values."
    )

"""The report's figures (the robot sketch, the equivalents of Figs. 3-7, the controllability maps).

matplotlib enters eectl here, through its object API only (``Figure`` with the
Agg canvas, no pyplot state).  Every figure function takes the typed results of
`eectl.store.results` or plain data (the sampled trajectory, the numbers of `eectl.reporting.maps`)
and returns a matplotlib ``Figure``; `svg` and `pdf` turn it into the report's
inline SVG and its own PDF file.  The output is deterministic: ``svg.hashsalt``
is fixed, no date is written, and element ids carry a per-figure prefix so that
several figures can be inlined in one HTML page.  `animation` writes the motion
as an SVG of its own (SMIL), for the HTML page.

Figures are drawn at their print size: `FULL` wide for the text width of the
A4 page (~17 cm), `HALF` for two side by side, with fonts of 8 pt and more.
Units are given per coordinate (``"m"``, ``"rad"`` or ``""`` when the robot
file does not say, as for explicit models); forces are in N.
"""

from __future__ import annotations

import functools
import io
import re

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import ListedColormap, SymLogNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Arc, FancyArrowPatch, Patch, Polygon
from matplotlib.ticker import MaxNLocator

from eectl.store.results import SteerResult

#: Fixed settings under which every figure is drawn (deterministic ids, real text, print-size fonts).
STYLE = {
    "svg.hashsalt": "eectl-report",
    "svg.fonttype": "none",
    "font.family": "DejaVu Sans",
    "font.size": 8.5,
    "axes.titlesize": 9,
    "axes.labelsize": 8.5,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "legend.fontsize": 8,
    "axes.formatter.useoffset": False,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
}
#: Figure widths in inches: the A4 text width (16.5 cm), and half of it for two side by side.
FULL, HALF = 6.5, 3.35
#: Below this (relative to the scale of the data), a value is rounding noise and shown as 0.
NOISE = 1e-9
CORNERS = "ABCD"
#: Colours of (26): fails, holds, model singular.
STATE_COLOURS = ("#d9534f", "#5cb85c", "#555555")
_STATES = ListedColormap(list(STATE_COLOURS))


def label(name: str, unit: str, suffix: str = "") -> str:
    """An axis label: the quantity, then its unit in brackets (omitted when unknown)."""
    return f"{name} [{unit}{suffix}]" if unit else f"{name} (units of the robot file)"


def derivative_unit(unit: str, order: int) -> str:
    if not unit:
        return ""
    return f"{unit}/s" if order == 1 else f"{unit}/s²"


def number(x: float, scale: float = 1.0, digits: int = 4) -> str:
    """``x`` with ``digits`` significant digits; 0 when below `NOISE` times ``scale`` (rounding noise)."""
    return "0" if abs(x) <= NOISE * max(abs(scale), 1.0) else f"{x:.{digits}g}"


def drawn(function):
    """Run a figure function under STYLE (fonts and sizes are read when the artists are made)."""

    @functools.wraps(function)
    def under_style(*args, **kwargs):
        with matplotlib.rc_context(STYLE):
            return function(*args, **kwargs)

    return under_style


def _new(width=FULL, height=3.4, rows=1, cols=1, **kwargs):
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False, **kwargs)
    return fig, axes


def svg(fig: Figure, prefix: str) -> str:
    """The SVG text of ``fig``, its ids prefixed with ``prefix`` (unique in one HTML page)."""
    with matplotlib.rc_context(STYLE):
        buffer = io.StringIO()
        fig.savefig(buffer, format="svg", metadata={"Date": None, "Creator": "eectl (matplotlib)"})
    text = buffer.getvalue()
    text = re.sub(r'id="([^"]+)"', rf'id="{prefix}-\1"', text)
    text = re.sub(r"url\(#([^)]+)\)", rf"url(#{prefix}-\1)", text)
    return re.sub(r'xlink:href="#([^"]+)"', rf'xlink:href="#{prefix}-\1"', text)


def pdf(fig: Figure) -> bytes:
    """The PDF of ``fig``, without dates (byte-reproducible)."""
    with matplotlib.rc_context(STYLE):
        buffer = io.BytesIO()
        fig.savefig(buffer, format="pdf", metadata={"CreationDate": None, "ModDate": None, "Creator": "eectl"})
    return buffer.getvalue()


def svg_and_pdf(fig: Figure, prefix: str) -> tuple[str, bytes]:
    """`svg` and `pdf` of ``fig``: the layout is computed once, for the SVG, and kept for the PDF."""
    text = svg(fig, prefix)
    fig.set_layout_engine("none")  # the axes keep the positions the constrained layout gave them
    return text, pdf(fig)


def _legend_below(fig, handles=None, ncol=2):
    """The legend under the axes, outside them: it covers no data and no label."""
    kwargs = {"handles": handles} if handles is not None else {}
    return fig.legend(loc="outside lower center", ncol=ncol, frameon=False, **kwargs)


def _steady(values: np.ndarray) -> np.ndarray:
    """``values`` with rounding noise removed: a column constant within `NOISE` is drawn constant."""
    values = np.asarray(values, dtype=float)
    scale = max(float(np.max(np.abs(values))) if values.size else 0.0, 1.0)
    if values.size and np.ptp(values) <= NOISE * scale:
        mean = float(np.mean(values))
        return np.full_like(values, 0.0 if abs(mean) <= NOISE * scale else mean)
    return values


def _minimum_span(ax, values, span=1.0):
    """Give a constant curve a y axis of ``span`` around it instead of a range of rounding noise."""
    values = np.asarray(values, dtype=float)
    if values.size and np.ptp(values) == 0:
        ax.set_ylim(values[0] - span / 2, values[0] + span / 2)


# ---------------------------------------------------------------------------- robot sketch (Figs. 1-2)


@drawn
def robot_sketch(sketch: dict, unit: str = "m") -> Figure:
    """The chain at one configuration (the paper's Figs. 1-2): base, links, joints (circles:
    revolute, blocks: prismatic), end effector, and an arrow per coordinate in its positive sense.

    ``sketch`` is `eectl.reporting.maps.sketch` as plain data.
    """
    P, joints = np.asarray(sketch["points"], float), sketch["joints"]
    size = max(float(np.ptp(P[:, 0])), float(np.ptp(P[:, 1])), 1e-3)
    fig, ((ax,),) = _new(4.6, 3.9)
    ax.plot(P[:, 0], P[:, 1], "-", color="#3b6ea5", lw=3.5, solid_capstyle="round", zorder=2)
    half = 0.035 * size  # of a prismatic joint's block
    first = joints[0]["type"] == "prismatic" and sketch["directions"][0]
    _base(ax, P[0], -np.asarray(first) if first else np.array([0.0, -1.0]), size, half)
    for i, (joint, direction) in enumerate(zip(joints, sketch["directions"])):
        here = P[i + 1]
        if joint["type"] == "prismatic":
            d = np.asarray(direction or (1.0, 0.0), float)
            n = np.array([-d[1], d[0]])
            ahead = [p - here for p in P[i + 2 :] if np.hypot(*(p - here)) > 1e-9 * size]
            side = -n if ahead and np.dot(n, ahead[0]) > 0 else n  # the arrow beside the block, away from the link
            ax.plot(*np.array([here - 0.5 * size * d, here + 0.5 * size * d]).T, "-", color="0.6", lw=0.8, zorder=1)
            _block(ax, here, d, half)
            _arrow(ax, here + 2.2 * half * side, d, 0.22 * size, joint["name"])
        else:
            ax.add_patch(matplotlib.patches.Circle(here, 0.6 * half, fc="white", ec="k", lw=1.4, zorder=5))
            if direction is not None:
                _angle_arrow(ax, here, direction, P[i + 2] - here, 0.28 * size, joint["name"])
    ax.plot(*P[-1], "o", color="C3", ms=7, zorder=5)
    ax.annotate("end effector", P[-1], xytext=(8, 8), textcoords="offset points", color="C3")
    q = ", ".join(number(x) for x in sketch["q"])
    ax.set_title(f"The robot at q = ({q})")
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.18)
    ax.set_xlabel(label("x", unit))
    ax.set_ylabel(label("y", unit))
    return fig


def _base(ax, point, away, size, gap):
    """The fixed base: a hatched block on the side ``away`` of the start of the chain (below it, or
    behind the rail of a first prismatic joint), joined to it by a short post."""
    n = np.array([-away[1], away[0]])
    near = np.asarray(point) + 2 * gap * away
    w, h = 0.11 * size, 0.04 * size
    corners = [near + a * w * n + b * h * away for a, b in ((-1, 0), (1, 0), (1, 1), (-1, 1))]
    ax.plot(*np.array([point, near]).T, "-", color="k", lw=1.4, zorder=3)
    ax.add_patch(Polygon(corners, closed=True, fc="0.85", ec="k", hatch="////", lw=1, zorder=3))
    ax.annotate(
        "base",
        near + h * away,
        xytext=tuple(4 * away),
        textcoords="offset points",
        ha="center" if abs(away[0]) < 0.5 else ("left" if away[0] > 0 else "right"),
        va="center" if abs(away[1]) < 0.5 else ("bottom" if away[1] > 0 else "top"),
    )


def _block(ax, centre, direction, half):
    """A prismatic joint: a block along its slide ``direction``."""
    d = np.asarray(direction, float)
    n = np.array([-d[1], d[0]])
    corners = [centre + a * 1.4 * half * d + b * half * n for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    ax.add_patch(Polygon(corners, closed=True, fc="white", ec="k", lw=1.4, zorder=4))


def _arrow(ax, tail, direction, length, name):
    """q_i of a prismatic joint: an arrow from its block, in the sense of increasing q_i."""
    head = tail + length * direction
    ax.add_patch(FancyArrowPatch(tail, head, arrowstyle="-|>", mutation_scale=10, color="k", lw=1.2, zorder=4))
    ax.annotate(name, head, xytext=tuple(9 * direction), textcoords="offset points", ha="center", va="center")


def _angle_arrow(ax, centre, reference, link, radius, name):
    """q_i of a revolute joint: a dashed line where q_i = 0 and an arc, in the positive sense,
    from it to the link (at least 35 degrees, so that a zero angle still shows its sense)."""
    start = np.degrees(np.arctan2(reference[1], reference[0]))
    angle = np.degrees(np.arctan2(link[1], link[0])) - start
    angle = (angle + 180) % 360 - 180
    sweep = angle if angle > 35 else 35.0
    end = np.asarray(centre) + 1.3 * radius * np.asarray(reference)
    ax.plot([centre[0], end[0]], [centre[1], end[1]], "--", color="0.4", lw=0.9, zorder=1)
    ax.add_patch(Arc(centre, 2 * radius, 2 * radius, theta1=start, theta2=start + sweep, color="k", lw=1.2))
    head = np.radians(start + sweep)
    tip = np.asarray(centre) + radius * np.array([np.cos(head), np.sin(head)])
    tangent = np.array([-np.sin(head), np.cos(head)])
    ax.add_patch(
        FancyArrowPatch(tip - 0.05 * radius * tangent, tip, arrowstyle="-|>", mutation_scale=10, color="k", lw=1.2)
    )
    middle = start + sweep / 2
    middle = np.radians(middle if abs(middle - start - angle) > 12 else start + sweep + 12)  # not on the link
    ax.annotate(
        name,
        np.asarray(centre) + radius * np.array([np.cos(middle), np.sin(middle)]),
        xytext=tuple(9 * np.array([np.cos(middle), np.sin(middle)])),
        textcoords="offset points",
        ha="center",
        va="center",
    )


# ---------------------------------------------------------------------------- Fig. 3


def skewed_loop(origin, cycle) -> np.ndarray:
    """The q_a path of a skewed cycle (`eectl.steering.cycle.cycle_pieces`), sampled: (k, 2)."""
    from eectl.steering.cycle import cycle_pieces, qa_samples

    delta = cycle.duration / (3 + cycle.skew)
    return qa_samples(origin, np.zeros(2), cycle_pieces(delta, (*cycle.U, cycle.skew)))


def rectangle_corners(origin, sides):
    """Corners A, B, C, D of the rectangle of Sect. 6 in the q_a plane.

    AB moves q_a1 by ``sides[0]`` (u1 = +-U1), BC moves q_a2 by ``sides[1]``,
    CD and DA go back.
    """
    (a1, a2), (d1, d2) = origin, sides
    return np.array([[a1, a2], [a1 + d1, a2], [a1 + d1, a2 + d2], [a1, a2 + d2]])


def _corner_labels(ax, corners):
    """A-D at the corners, away from the centre; corners that coincide (a side of length 0)
    share one label, "A = B", set off to the side."""
    span = max(float(np.ptp(corners[:, 0])), float(np.ptp(corners[:, 1])), 1e-12)
    centre = corners.mean(axis=0)
    groups = []
    for name, point in zip(CORNERS, corners):
        for group in groups:
            if np.hypot(*(group[1] - point)) <= 1e-9 * span:
                group[0].append(name)
                break
        else:
            groups.append(([name], point))
    for names, point in groups:
        away = np.sign(np.round((point - centre) / span, 9))
        if away[0] == 0:
            away[0] = 1.0  # a vertical rectangle of width 0: labels to the right
        if away[1] == 0:
            away[1] = 1.0
        ax.annotate(
            " = ".join(names),
            point,
            xytext=(10 * away[0], 8 * away[1]),
            textcoords="offset points",
            ha="left" if away[0] > 0 else "right",
            va="center",
            fontweight="bold",
        )


@drawn
def rectangular_path(steer: SteerResult, units: dict) -> Figure:
    """Fig. 3: the rectangular path of every cycle in the q_a plane, corners A-D (a skewed cycle: its loop).

    A side of length 0 (U_i = 0) leaves a segment; its legend entry says which coordinate moves.
    """
    active = steer.active
    origin = [steer.after_phase1_q[steer.coordinates.index(x)] for x in active]
    fig, ((ax,),) = _new(4.8, 4.4)
    for number_, cycle in enumerate(steer.cycles):
        colour = f"C{number_ % 10}"
        sides = [cycle.sides[x] for x in active]
        scale = max(map(abs, (*cycle.U, *sides)))
        amplitudes = f"U = ({number(cycle.U[0], scale)}, {number(cycle.U[1], scale)})"
        still = [x for x, side in zip(active, sides) if abs(side) <= NOISE * max(scale, 1.0)]
        if cycle.skew != 1.0:  # q_a1 and q_a2 move together for a while: the loop cuts two corners
            path, style, name = skewed_loop(origin, cycle), "--", f"cycle {number_ + 1} (skewed {cycle.skew:g})"
            arrows = [(path[len(path) // 4], path[len(path) // 4 + 1])]
        else:
            corners = rectangle_corners(origin, sides)
            path, style, name = np.vstack([corners, corners[:1]]), "-", f"cycle {number_ + 1}"
            arrows = [(a + 0.4 * (b - a), a + 0.5 * (b - a)) for a, b in zip(path, path[1:]) if np.any(a != b)]
        if len(still) == 1:
            (moving,) = [x for x in active if x not in still]
            name += f" (U{active.index(still[0]) + 1} = 0: the cycle moves only {moving})"
        ax.plot(path[:, 0], path[:, 1], style, lw=1.6, color=colour, label=f"{name}: {amplitudes}")
        for tail, head in arrows:
            ax.annotate("", xy=head, xytext=tail, arrowprops={"arrowstyle": "->", "color": colour, "lw": 1.4})
        if number_ == 0 and cycle.skew == 1.0:
            _corner_labels(ax, corners)
    ax.plot(*origin, "ko", ms=4)
    ax.set_xlabel(label(active[0], units[active[0]]))
    ax.set_ylabel(label(active[1], units[active[1]]))
    ax.set_title("Rectangular path in the $q_a$ plane (Fig. 3)")
    ax.margins(0.2)
    x0, x1, y0, y1 = (*ax.get_xlim(), *ax.get_ylim())
    span = max(x1 - x0, y1 - y0)
    if x1 - x0 < 0.2 * span:  # a segment along q_a2: give q_a1 an axis of comparable size
        ax.set_xlim((x0 + x1) / 2 - span / 2, (x0 + x1) / 2 + span / 2)
    if y1 - y0 < 0.2 * span:
        ax.set_ylim((y0 + y1) / 2 - span / 2, (y0 + y1) / 2 + span / 2)
    _legend_below(fig, ncol=1)
    return fig


# ---------------------------------------------------------------------------- Fig. 4


def _gaps(x, defined):
    """The runs of ``x`` where ``defined`` is False, as (first, last) values."""
    x, missing = np.asarray(x), ~np.asarray(defined, bool)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], missing.astype(int), [0]])))
    return [(x[a], x[b - 1]) for a, b in zip(edges[::2], edges[1::2])]


@drawn
def velocity_change_curve(steer: SteerResult, units: dict) -> Figure:
    """Fig. 4: change of q_b' after one cycle against U2 (U1 of the first cycle), U2* marked.

    Where a cycle would pass near the singular set of (5) there is no value: shaded, and said so.
    """
    curve = steer.velocity_curve
    (b,), a2 = steer.passive, steer.active[1]
    change = np.array(curve.velocity_change, dtype=float)  # None (near the singular set) -> gap
    scale = float(np.nanmax(np.abs(change))) if np.isfinite(change).any() else 1.0
    target = steer.cycles[0].velocity_change
    target = 0.0 if number(target, scale) == "0" else target
    fig, ((ax,),) = _new(FULL, 3.4)
    step = (curve.U2[-1] - curve.U2[0]) / max(1, len(curve.U2) - 1) / 2
    for first, last in _gaps(curve.U2, np.isfinite(change)):
        ax.axvspan(first - step, last + step, color="0.85", lw=0, label="no value: the cycle meets the singular set")
    ax.plot(curve.U2, change, "-", color="C0", lw=1.6, label=f"one cycle, U1 = {number(curve.U1)}")
    ax.axhline(target, color="C3", ls="--", lw=1, label=f"required change {number(target, scale)}")
    ax.plot([curve.U2_star], [target], "o", color="C3", ms=6)
    below = target > np.nanmean(change[np.asarray(curve.U2) < curve.U2_star]) if np.isfinite(change).any() else 0
    ax.annotate(
        f"U2* = {number(curve.U2_star)}",
        (curve.U2_star, target),
        xytext=(10, -14 if below else 8),
        textcoords="offset points",
        color="C3",
    )
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xlabel(label("U2", derivative_unit(units[a2], 2)))
    ax.set_ylabel(label(f"change of d{b}/dt", derivative_unit(units[b], 1)))
    ax.set_title(f"Velocity change of {b} after one cycle against U2 (Fig. 4)")
    _legend_below(fig, ncol=3)
    return fig


# ---------------------------------------------------------------------------- Figs. 5, 6


def _shade(ax, windows):
    for number_, (t0, t1) in enumerate(windows):
        ax.axvspan(t0, t1, color="0.5" if number_ % 2 else "0.75", alpha=0.12, lw=0)


@drawn
def joint_variables(t, q, names, units, window, title="Joint variables along the cycle (Fig. 5)") -> Figure:
    """Fig. 5: each joint variable against time over ``window`` = (t0, t1).

    A variable constant within rounding noise is drawn constant, on an axis of unit span.

    Parameters
    ----------
    t : ndarray, (k,)
    q : ndarray, (k, n)
    names : list of str, length n
    units : dict name -> unit
    window : (float, float)
    """
    t, q = np.asarray(t), np.asarray(q)
    keep = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    fig, axes = _new(FULL, 1.3 + 1.05 * len(names), rows=len(names), sharex=True)
    for i, (ax,) in enumerate(axes):
        values = _steady(q[keep, i])
        ax.plot(t[keep], values, color=f"C{i}", lw=1.5)
        _minimum_span(ax, values)
        ax.set_ylabel(label(names[i], units[names[i]]))
    axes[-1][0].set_xlabel("time t [s]")
    axes[0][0].set_title(title)
    return fig


@drawn
def forces(t, F, window, cycle_windows=()) -> Figure:
    """Fig. 6: the end-effector forces Fx, Fy of (7) against time over ``window``.

    t : (k,); F : (k, 2).
    """
    t, F = np.asarray(t), np.asarray(F)
    keep = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    fig, ((ax,),) = _new(FULL, 3.2)
    _shade(ax, cycle_windows)
    ax.plot(t[keep], _steady(F[keep, 0]), color="C0", lw=1.5, label="Fx")
    ax.plot(t[keep], _steady(F[keep, 1]), color="C1", lw=1.5, label="Fy")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("end-effector force [N]")
    ax.set_title("Cartesian forces on the end effector along the cycle (Fig. 6)")
    _legend_below(fig)
    return fig


# ---------------------------------------------------------------------------- Fig. 7


def _joint_markers(ax, frame, joints, colour, size=4.0, zorder=3):
    """Joints of one arm drawing: circles (revolute), squares (prismatic), at each joint's link origin."""
    for i, joint in enumerate(joints):
        marker = "o" if joint["type"] == "revolute" else "s"
        ax.plot(*frame[i + 1], marker, ms=size, mfc="white", mec=colour, mew=1.0, zorder=zorder)


@drawn
def stroboscopic(frames, path, corners, unit="m", joints=(), times=()) -> Figure:
    """Fig. 7: the arm at a few instants (coloured by time), the end-effector path and A'-E'.

    Parameters
    ----------
    frames : list of ndarray, each (p, 2)
        Base, link origins and tip at one instant (empty for explicit models).
    path : ndarray, (k, 2)
        The end-effector position along the motion.
    corners : ndarray, (5, 2)
        Images of A, B, C, D and A again (A'..E').
    joints : list of {"name", "type"}, one per joint (the markers)
    times : the instant of each frame, in s (the colour bar)
    """
    path, corners = np.asarray(path), np.asarray(corners)
    fig, ((ax,),) = _new(FULL, 4.6)
    colours = ListedColormap(matplotlib.colormaps["viridis"](np.linspace(0, 0.85, 256)))  # no pale yellow
    span = (min(times), max(times)) if len(times) else (0.0, 1.0)
    for frame, time in zip(frames, times if len(times) else np.zeros(len(frames))):
        frame = np.asarray(frame)
        colour = colours((time - span[0]) / ((span[1] - span[0]) or 1.0))
        ax.plot(frame[:, 0], frame[:, 1], "-", color=colour, lw=1.3, alpha=0.85)
        _joint_markers(ax, frame, joints, colour)
    if len(frames):
        base = np.asarray(frames[0])[0]
        ax.plot(*base, marker="^", color="k", ms=9, zorder=4, ls="none", label="base")
        ax.plot([], [], "o", mfc="white", mec="k", ls="none", label="revolute joint")
        ax.plot([], [], "s", mfc="white", mec="k", ls="none", label="prismatic joint")
        mappable = matplotlib.cm.ScalarMappable(matplotlib.colors.Normalize(*span), colours)
        fig.colorbar(mappable, ax=ax, label="time t of the arm drawing [s]", shrink=0.85)
    else:
        base = path.mean(axis=0)
    ax.plot(path[:, 0], path[:, 1], "-", color="C3", lw=1.8, label="end-effector path", zorder=5)
    ax.plot(corners[:, 0], corners[:, 1], "s", color="C3", ms=4, zorder=6)
    _primed_labels(ax, corners, base)
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.08)
    ax.set_xlabel(label("x", unit))
    ax.set_ylabel(label("y", unit))
    title = (
        "Stroboscopic arm motion along the cycle (Fig. 7)"
        if len(frames)
        else "End-effector path along the cycle (Fig. 7; no link geometry in an explicit model)"
    )
    ax.set_title(title)
    _legend_below(fig, ncol=4)
    return fig


def _primed_labels(ax, corners, base):
    """A'-E' beyond the tip, away from the base (where no link is); two that coincide share a label."""
    scale = max(float(np.ptp(corners[:, 0])), float(np.ptp(corners[:, 1])), 1e-12)
    shown = []
    for name, point in zip(("A'", "B'", "C'", "D'", "E'"), corners):
        near = [s for s in shown if np.hypot(*(s[1] - point)) < 0.04 * scale]
        if near:
            near[0][0].set_text(f"{near[0][0].get_text()} = {name}")
            continue
        away = point - base
        away = away / (np.hypot(*away) or 1.0)
        text = ax.annotate(
            name,
            point,
            xytext=tuple(12 * away),
            textcoords="offset points",
            color="C3",
            fontweight="bold",
            ha="left" if away[0] >= 0 else "right",
            va="bottom" if away[1] >= 0 else "top",
            zorder=7,
        )
        shown.append((text, point))


# ---------------------------------------------------------------------------- phase 1 and whole motion


@drawn
def phase1(t, q, u, names, units, active, phase1_time) -> Figure:
    """Phase 1 (time-optimal bang-bang on each q_a): q_a and u against time.

    t : (k,); q : (k, n); u : (k, m); active : names of q_a.
    """
    t, q, u = np.asarray(t), np.asarray(q), np.asarray(u)
    keep = t <= phase1_time + 1e-9
    fig, ((top,), (bottom,)) = _new(FULL, 4.2, rows=2, sharex=True)
    for i, name in enumerate(active):
        top.plot(t[keep], _steady(q[keep, names.index(name)]), color=f"C{i}", lw=1.5, label=name)
        bottom.step(t[keep], u[keep, i], where="post", color=f"C{i}", ls="--", lw=1.5, label=f"u{i + 1} ({name})")
    top.set_ylabel(label("q_a", "/".join(sorted({units[a] for a in active if units[a]}))))
    bottom.set_ylabel(label("u", "/".join(sorted({derivative_unit(units[a], 2) for a in active if units[a]}))))
    bottom.set_xlabel("time t [s]")
    top.set_title(f"Phase 1: q_a to its goal in T1 = {number(phase1_time)} s")
    _legend_below(fig, ncol=4)
    return fig


def whole_motion(t, q, names, units, phase1_time) -> Figure:
    """The whole motion (phase 1, then phase 2) of every joint variable."""
    return joint_variables(
        t,
        q,
        names,
        units,
        (float(np.min(t)), float(np.max(t))),
        title=f"The whole motion (phase 1 ends at T1 = {number(phase1_time)} s)",
    )


# ---------------------------------------------------------------------------- controllability maps


def _image(axes):
    """imshow arguments for values on the tensor grid ``axes`` (cells centred on the points).

    A raster image (embedded PNG) keeps a 101 x 101 map small in the SVG."""
    (x, y) = axes
    dx, dy = (x[-1] - x[0]) / (2 * (len(x) - 1)), (y[-1] - y[0]) / (2 * (len(y) - 1))
    return {
        "origin": "lower",
        "aspect": "auto",
        "interpolation": "nearest",
        "extent": (x[0] - dx, x[-1] + dx, y[0] - dy, y[-1] + dy),
    }


def _state_grid(maps, j, k):
    singular = np.asarray(maps["singular"], bool)
    holds = np.asarray(maps["holds"][f"{j},{k}"], bool)
    return np.where(singular, 2, np.where(holds, 1, 0))


def _state_bands(ax, x, state, colours=STATE_COLOURS):
    """Shade a 1-D grid by state (an index into ``colours``), each band centred on its grid points."""
    x = np.asarray(x, float)
    edges = np.concatenate([[x[0]], (x[1:] + x[:-1]) / 2, [x[-1]]])
    start = 0
    for i in range(1, len(x) + 1):
        if i == len(x) or state[i] != state[start]:
            ax.axvspan(edges[start], edges[i], color=colours[state[start]], alpha=0.28, lw=0)
            start = i


def _robust_limits(values, floor=1e-12):
    """Limits of a curve that blows up at the singular set: 1.3 x its 90th percentile of |value|."""
    finite = np.abs(values[np.isfinite(values)])
    top = 1.3 * float(np.percentile(finite, 90)) if finite.size else 1.0
    return (-top, top) if top > floor else (-1.0, 1.0)


@drawn
def condition26_map(maps: dict, j: int, k: int, units: dict, title: str, exceptional=None) -> Figure:
    """Where (26) holds with the pair (j, k), fails, or the model is singular, over the grid.

    ``maps`` is `grid_maps` as plain data: ``coordinates``, ``axes``, ``singular``, ``holds``
    {"j,k": mask}, ``psi`` {"j,k": values} and ``det_psi``.  Over a plane: an image of the
    three states.  Along one coordinate: the curves psi_jj and psi_jk of (27) (which (26) needs
    zero and nonzero) over bands of the states.  ``exceptional``, (equation, psi_jk on the grid),
    draws the exceptional set psi_jk = 0.
    """
    state = _state_grid(maps, j, k)
    coords, axes = maps["coordinates"], [np.asarray(a) for a in maps["axes"]]
    fig, ((ax,),) = _new(HALF, 3.5)
    legend = [Patch(color=c, label=s) for c, s in zip(STATE_COLOURS, ["fails", "holds", "singular"])]
    holds = 100 * float(np.mean(state == 1))
    if len(coords) == 2:
        ax.imshow(state.T, cmap=_STATES, vmin=0, vmax=2, **_image(axes))
        ax.set_ylabel(label(coords[1], units[coords[1]]))
        ax.grid(False)
    elif len(coords) == 1:
        _state_bands(ax, axes[0], state)
        (a, b) = sorted((j, k))
        jj, jk = (np.array(maps["psi"][key], dtype=float) for key in (f"{j},{j}", f"{a},{b}"))
        ax.plot(axes[0], np.where(np.isfinite(jj), _steady(np.nan_to_num(jj)), np.nan), "-", lw=1.5)
        ax.plot(axes[0], jk, "-", lw=1.5, color="C4")
        legend += [Line2D([], [], color="C0", label=f"ψ{j}{j} (needs 0)"), Line2D([], [], color="C4", label=f"ψ{a}{b}")]
        ax.set_ylim(*_robust_limits(np.concatenate([jj, jk])))
        ax.set_ylabel("ψ of (27) (units of the model)")
    else:
        ax.text(0.5, 0.5, "constant over q", transform=ax.transAxes, ha="center")
    if exceptional is not None:
        legend.append(_exceptional_set(ax, coords, axes, *exceptional))
    ax.set_xlabel(label(coords[0], units[coords[0]]) if coords else "(constant over q)")
    ax.set_title(f"{title}\nholds on {holds:.4g} % of the grid")
    _legend_below(fig, legend, ncol=3)
    return fig


def _exceptional_set(ax, coords, axes, equation, psi):
    """Draw psi = 0 (the exceptional set) as a black curve or vertical lines; its legend entry."""
    values = np.ma.masked_invalid(psi)
    if len(coords) == 2 and np.nanmin(psi) < 0 < np.nanmax(psi):
        ax.contour(axes[0], axes[1], values.T, levels=[0], colors="k", linewidths=1.0)
    elif len(coords) == 1:
        s = np.sign(np.nan_to_num(psi))
        for i in np.flatnonzero((s[:-1] * s[1:] < 0) | (s[:-1] == 0)):
            ax.axvline(axes[0][i] if s[i] == 0 else (axes[0][i] + axes[0][i + 1]) / 2, color="k", lw=1.0)
    return Line2D([], [], color="k", lw=1.0, label=f"exceptional set: {equation}")


def _sign_colours():
    """Blue for det Psi < 0, red for > 0, each from a clearly coloured light shade (near 0) to dark:
    the sign shows first, the shade gives the size."""
    blues, reds = matplotlib.colormaps["Blues"], matplotlib.colormaps["Reds"]
    shades = np.linspace(0.3, 1.0, 128)
    return ListedColormap([blues(x) for x in shades[::-1]] + [reds(x) for x in shades]).with_extremes(
        bad=STATE_COLOURS[2]
    )


def _symlog_ticks(linear, top):
    """Ticks 0, and one or two decades each side of it up to ``top``, labelled -10^k ... 10^k."""
    low, high = int(round(np.log10(linear))), int(np.floor(np.log10(top)))
    powers = sorted({high, (low + high + 1) // 2} if high - low >= 4 else {max(low, high)})  # none beside 0
    ticks = [-(10.0**k) for k in powers[::-1]] + [0.0] + [10.0**k for k in powers]
    labels = [f"$-10^{{{k}}}$" for k in powers[::-1]] + ["0"] + [f"$10^{{{k}}}$" for k in powers]
    return ticks, labels


def negative_fraction(det) -> float:
    """The fraction of the grid where det Psi < 0 (Psi indefinite; singular points count as not)."""
    det = np.asarray(det, float)
    return float(np.mean(np.nan_to_num(det, nan=0.0) < 0))


@drawn
def det_psi_map(maps: dict, units: dict, title: str) -> Figure:
    """det Psi (m = 2) over the grid, on a symmetric log scale: blue < 0 (Psi indefinite: (26) holds
    after an input change), red > 0, the singular set grey; the negative fraction in the title."""
    det = np.asarray(maps["det_psi"], float)
    coords, axes = maps["coordinates"], [np.asarray(a) for a in maps["axes"]]
    finite = np.abs(det[np.isfinite(det) & (det != 0)])
    linear = 10.0 ** np.floor(np.log10(np.percentile(finite, 10))) if finite.size else 1.0  # linear within +-linear
    top = float(finite.max()) if finite.size else 1.0
    norm = SymLogNorm(linthresh=linear, vmin=-top, vmax=top, base=10)
    scale_name = f"det Ψ (symmetric log scale, linear within ±{number(linear, digits=2)})"
    fig, ((ax,),) = _new(HALF, 3.5)
    if len(coords) == 2:
        mesh = ax.imshow(np.ma.masked_invalid(det).T, cmap=_sign_colours(), norm=norm, **_image(axes))
        if np.nanmin(det) < 0 < np.nanmax(det):
            ax.contour(axes[0], axes[1], np.ma.masked_invalid(det).T, levels=[0], colors="k", linewidths=0.8)
        bar = fig.colorbar(mesh, ax=ax, location="bottom", shrink=0.95, pad=0.02)
        ticks, names = _symlog_ticks(linear, top)
        bar.set_ticks(ticks, labels=names)
        bar.set_label(scale_name)
        ax.set_ylabel(label(coords[1], units[coords[1]]))
        ax.grid(False)
    elif len(coords) == 1:
        negative = np.nan_to_num(det, nan=0.0) < 0
        colours = (_sign_colours()(0.8), _sign_colours()(0.2), STATE_COLOURS[2])  # > 0, < 0, singular
        _state_bands(ax, axes[0], np.where(np.isfinite(det), np.where(negative, 1, 0), 2), colours)
        ax.plot(axes[0], det, "-", color="C0", lw=1.4)
        ax.axhline(0, color="k", lw=0.6)
        ax.set_yscale("symlog", linthresh=linear)
        ax.set_ylim(min(np.nanmin(det), -linear), max(np.nanmax(det), linear))
        ax.set_ylabel(scale_name.replace(", linear", ",\nlinear"))
    ax.set_xlabel(label(coords[0], units[coords[0]]) if coords else "(constant over q)")
    ax.set_title(f"{title}\ndet Ψ < 0 on {100 * negative_fraction(det):.4g} % of the grid")
    return fig


# ---------------------------------------------------------------------------- animation (HTML only)


def animation(motion: dict, joints, unit: str = "m", width: float = 480.0) -> str:
    """The whole motion as an SVG that plays itself (SMIL ``<animate>``, no script, no URL).

    ``motion``: ``t`` (s) and ``frames`` (base, link origins, tip per instant) of `eectl.reporting.maps`.
    The arm moves in real time, leaving the end-effector path; a bar shows the time.
    """
    t = np.asarray(motion["t"], float)
    frames = np.asarray(motion["frames"], float)  # (k, p, 2)
    low, high = frames.reshape(-1, 2).min(axis=0), frames.reshape(-1, 2).max(axis=0)
    span = max(float(np.max(high - low)), 1e-9)
    low, high = low - 0.08 * span, high + 0.08 * span
    scale = width / float(high[0] - low[0])
    height = max(120.0, float(high[1] - low[1]) * scale)
    screen = np.stack([(frames[..., 0] - low[0]) * scale, height - (frames[..., 1] - low[1]) * scale], axis=-1)
    duration = float(t[-1] - t[0]) or 1.0
    key_times = ";".join(f"{x:.4f}" for x in (t - t[0]) / duration)
    timing = f'dur="{duration:.4g}s" repeatCount="indefinite" keyTimes="{key_times}"'

    def values(series):
        return ";".join(series)

    def animate(attribute, series):
        return f'<animate attributeName="{attribute}" {timing} values="{values(series)}"/>'

    fmt = lambda x: f"{x:.1f}"  # noqa: E731
    arm = [" ".join(f"{fmt(x)},{fmt(y)}" for x, y in frame) for frame in screen]
    tip = screen[:, -1, :]
    parts = [
        f'<svg class="animation" viewBox="0 0 {fmt(width)} {fmt(height + 30)}" width="{fmt(width)}" '
        f'height="{fmt(height + 30)}" role="img" aria-label="animation of the motion">',
        f'<rect x="0" y="0" width="{fmt(width)}" height="{fmt(height)}" fill="#fafafa" stroke="#ccc"/>',
        '<polyline fill="none" stroke="#d62728" stroke-width="1.5" stroke-opacity="0.5" points="'
        + " ".join(f"{fmt(x)},{fmt(y)}" for x, y in tip)
        + '"/>',
        f'<path d="M{fmt(screen[0, 0, 0] - 9)},{fmt(screen[0, 0, 1] + 9)} h18 l-9,-14 z" fill="#222"/>',
        '<polyline fill="none" stroke="#3b6ea5" stroke-width="4" stroke-linecap="round" stroke-linejoin="round" '
        f'points="{arm[0]}">{animate("points", arm)}</polyline>',
    ]
    for i, joint in enumerate(joints):
        x, y = [fmt(v) for v in screen[:, i + 1, 0]], [fmt(v) for v in screen[:, i + 1, 1]]
        if joint["type"] == "revolute":
            parts.append(
                f'<circle r="5" fill="white" stroke="#000" stroke-width="1.5" cx="{x[0]}" cy="{y[0]}">'
                f"{animate('cx', x)}{animate('cy', y)}</circle>"
            )
        else:
            x = [fmt(float(v) - 6) for v in x]
            y = [fmt(float(v) - 5) for v in y]
            parts.append(
                f'<rect width="12" height="10" fill="white" stroke="#000" stroke-width="1.5" x="{x[0]}" y="{y[0]}">'
                f"{animate('x', x)}{animate('y', y)}</rect>"
            )
    parts.append(
        f'<circle r="4" fill="#d62728" cx="{fmt(tip[0, 0])}" cy="{fmt(tip[0, 1])}">'
        f"{animate('cx', [fmt(v) for v in tip[:, 0]])}{animate('cy', [fmt(v) for v in tip[:, 1]])}</circle>"
    )
    bar = width - 120
    parts += [
        f'<rect x="60" y="{fmt(height + 12)}" width="{fmt(bar)}" height="6" fill="#ddd"/>',
        f'<rect x="60" y="{fmt(height + 12)}" width="0" height="6" fill="#3b6ea5">'
        f'<animate attributeName="width" dur="{duration:.4g}s" repeatCount="indefinite" '
        f'values="0;{fmt(bar)}"/></rect>',
        f'<text x="55" y="{fmt(height + 19)}" text-anchor="end" font-size="11">t = {number(t[0])} s</text>',
        f'<text x="{fmt(width - 55)}" y="{fmt(height + 19)}" font-size="11">{number(t[-1])} s</text>',
        f'<text x="6" y="14" font-size="11" fill="#555">{len(t)} frames</text>',
        *_scale_bar(scale, width, height, unit),
        "</svg>",
    ]
    return "\n".join(parts)


def _scale_bar(scale, width, height, unit):
    """A bar of a round length (1, 2 or 5 times a power of 10) near a fifth of the width, labelled."""
    target = width / 5 / scale
    power = 10.0 ** np.floor(np.log10(target))
    length = max(x * power for x in (1, 2, 5) if x * power <= target)
    x1, y = width - 10, height - 12
    return [
        f'<path d="M{x1 - length * scale:.1f},{y} h{length * scale:.1f}" stroke="#000" stroke-width="2"/>',
        f'<text x="{x1 - length * scale / 2:.1f}" y="{y - 5}" text-anchor="middle" font-size="11">'
        f"{length:g} {unit or '(units of the robot file)'}</text>",
    ]


# ---------------------------------------------------------------------------- issue 15: plants, Monte Carlo, sweeps


@drawn
def replan_history(history, open_loop_error: float, tolerance: float) -> Figure:
    """The distance to the goal after each stretch of a re-planned run (log scale), beside the
    open-loop plan's miss on the same plant."""
    fig, axes = _new(height=3.0)
    ax = axes[0, 0]
    steps = np.arange(1, len(history) + 1)
    errors = [h["error"] for h in history]
    ax.semilogy(steps, errors, "o-", color="C0", label="re-planned: after each stretch")
    for i, h in enumerate(history, 1):
        ax.annotate(h["after"], (i, h["error"]), textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax.axhline(open_loop_error, color="C3", linestyle="--", label=f"open loop: {open_loop_error:.2g}")
    ax.axhline(tolerance, color="0.4", linestyle=":", label=f"tolerance {tolerance:g}")
    ax.set_xlabel("stretch run (phase 1 or cycle)")
    ax.set_ylabel("|(q - q_d, q')| at its end")
    ax.set_xticks(steps)
    _legend_below(fig, ncol=3)
    return fig


@drawn
def robustness_histogram(doc: dict) -> Figure:
    """The final errors of the Monte Carlo trials (log scale), open loop and re-planned."""
    fig, axes = _new(height=3.0)
    ax = axes[0, 0]
    runs = [("open_loop", "open loop", "C3")] + ([("replanned", "re-planned", "C0")] if "replanned" in doc else [])
    values = {k: [r[k]["error"] for r in doc["results"] if r[k]["error"]] for k, _, _ in runs}
    every = [v for vs in values.values() for v in vs]
    bins = np.logspace(np.log10(min(every)) - 0.1, np.log10(max(every)) + 0.1, 30) if every else 10
    for key, name, colour in runs:
        ax.hist(values[key], bins=bins, color=colour, alpha=0.6, label=f"{name} ({len(values[key])} trials)")
    ax.axvline(doc["tolerance"], color="0.4", linestyle=":", label=f"tolerance {doc['tolerance']:g}")
    ax.set_xscale("log")
    ax.set_xlabel("final |(q - q_d, q')| on the plant")
    ax.set_ylabel("trials")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_title(f"{doc['trials']} plants, parameters times U[{1 - doc['perturb']:g}, {1 + doc['perturb']:g}]")
    _legend_below(fig, ncol=3)
    return fig


@drawn
def sweep_map(doc: dict) -> Figure:
    """The fraction of the configuration grid where (26) holds, per choice of q_b, over the swept
    parameters (a heat map for two, curves for one)."""
    params = doc["parameters"]
    parts = [p["passive"] for p in doc["points"][0]["partitions"]]
    fig, axes = _new(height=3.0 if len(params) == 1 else 2.8, cols=len(parts) if len(params) == 2 else 1)
    values = np.array(
        [
            [np.nan if p.get("condition26") is None else p["condition26"] for p in point["partitions"]]
            for point in doc["points"]
        ]
    )
    if len(params) == 1:
        ax = axes[0, 0]
        for i, names in enumerate(parts):
            ax.plot(params[0]["values"], 100 * values[:, i], "o-", label=f"q_b = ({', '.join(names)})")
        ax.set_xlabel(params[0]["name"])
        ax.set_ylabel("(26) holds [% of the grid]")
        _legend_below(fig, ncol=3)
        return fig
    shape = (len(params[0]["values"]), len(params[1]["values"]))
    for i, names in enumerate(parts):
        ax = axes[0, i]
        image = ax.pcolormesh(
            params[1]["values"],
            params[0]["values"],
            100 * values[:, i].reshape(shape),
            vmin=0,
            vmax=100,
            cmap="viridis",
            shading="nearest",
        )
        ax.set_title(f"q_b = ({', '.join(names)})")
        ax.set_xlabel(params[1]["name"])
        if i == 0:
            ax.set_ylabel(params[0]["name"])
    fig.colorbar(image, ax=axes[0, -1], label="(26) holds [% of the grid]")
    return fig

"""The report's figures (the robot sketch, the equivalents of Figs. 3-7, the motion) and how all are drawn.

matplotlib enters eectl here, through its object API only (``Figure`` with the
Agg canvas, no pyplot state).  Every figure function takes the typed results of
`eectl.store.results` or plain data (the sampled trajectory, the numbers of `eectl.reporting.maps`)
and returns a matplotlib ``Figure``; `svg` and `pdf` turn it into the report's
inline SVG and its own PDF file.  The output is deterministic: ``svg.hashsalt``
is fixed, no date is written, and element ids carry a per-figure prefix so that
several figures can be inlined in one HTML page.  `animation` writes the motion
as an SVG of its own (SMIL), for the HTML page.  The controllability maps are drawn in
`eectl.reporting.map_figures`, the studies' figures in `eectl.reporting.study_figures`.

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
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.patches import Arc, FancyArrowPatch, Polygon

from eectl.defaults import TIP_FORCE
from eectl.steering.cycle import cycle_pieces, qa_samples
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
STATE_MAP = ListedColormap(list(STATE_COLOURS))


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


def new_figure(width=FULL, height=3.4, rows=1, cols=1, **kwargs):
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


def legend_below(fig, handles=None, ncol=2):
    """The legend under the axes, outside them: it covers no data and no label."""
    kwargs = {"handles": handles} if handles is not None else {}
    return fig.legend(loc="outside lower center", ncol=ncol, frameon=False, **kwargs)


def steady(values: np.ndarray) -> np.ndarray:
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
    fig, ((ax,),) = new_figure(4.6, 3.9)
    ax.plot(P[:, 0], P[:, 1], "-", color="#3b6ea5", lw=3.5, solid_capstyle="round", zorder=2)
    half = 0.035 * size  # of a prismatic joint's block
    first = joints[0]["type"] == "prismatic" and sketch["directions"][0]
    _base(ax, P[0], -np.asarray(first) if first else np.array([0.0, -1.0]), size, half)
    for i, (joint, direction) in enumerate(zip(joints, sketch["directions"])):
        here = P[i + 1]
        style = _JOINT_STYLES[joint.get("actuated")]
        if joint["type"] == "prismatic":
            d = np.asarray(direction or (1.0, 0.0), float)
            n = np.array([-d[1], d[0]])
            ahead = [p - here for p in P[i + 2 :] if np.hypot(*(p - here)) > 1e-9 * size]
            side = -n if ahead and np.dot(n, ahead[0]) > 0 else n  # the arrow beside the block, away from the link
            ax.plot(*np.array([here - 0.5 * size * d, here + 0.5 * size * d]).T, "-", color="0.6", lw=0.8, zorder=1)
            _block(ax, here, d, half, style)
            _arrow(ax, here + 2.2 * half * side, d, 0.22 * size, joint["name"])
        else:
            ax.add_patch(matplotlib.patches.Circle(here, 0.6 * half, lw=1.4, zorder=5, **style))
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


#: How a joint is drawn: by whether it has a motor (True), is free (False), or the inputs act at the tip (None).
_JOINT_STYLES = {
    None: {"fc": "white", "ec": "k"},
    True: {"fc": "#f2b134", "ec": "k"},
    False: {"fc": "white", "ec": "k", "ls": (0, (2, 1.5))},
}


def _block(ax, centre, direction, half, style=_JOINT_STYLES[None]):
    """A prismatic joint: a block along its slide ``direction``."""
    d = np.asarray(direction, float)
    n = np.array([-d[1], d[0]])
    corners = [centre + a * 1.4 * half * d + b * half * n for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    ax.add_patch(Polygon(corners, closed=True, lw=1.4, zorder=4, **style))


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
    fig, ((ax,),) = new_figure(4.8, 4.4)
    for number_, cycle in enumerate(steer.cycles):
        colour = f"C{number_ % 10}"
        sides = cycle.sides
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
    legend_below(fig, ncol=1)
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
    fig, ((ax,),) = new_figure(FULL, 3.4)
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
    legend_below(fig, ncol=3)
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
    fig, axes = new_figure(FULL, 1.3 + 1.05 * len(names), rows=len(names), sharex=True)
    for i, (ax,) in enumerate(axes):
        values = steady(q[keep, i])
        ax.plot(t[keep], values, color=f"C{i}", lw=1.5)
        _minimum_span(ax, values)
        ax.set_ylabel(label(names[i], units[names[i]]))
    axes[-1][0].set_xlabel("time t [s]")
    axes[0][0].set_title(title)
    return fig


@drawn
def forces(t, F, names, window, cycle_windows=()) -> Figure:
    """Fig. 6: the inputs of (7) (the paper's end-effector forces Fx, Fy) against time over ``window``.

    t : (k,); F : (k, m), one column per input, named by ``names``.
    """
    t, F = np.asarray(t), np.asarray(F)
    keep = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    fig, ((ax,),) = new_figure(FULL, 3.2)
    _shade(ax, cycle_windows)
    for i, name in enumerate(names):
        ax.plot(t[keep], steady(F[keep, i]), color=f"C{i}", lw=1.5, label=name)
    ax.set_xlabel("time t [s]")
    if tuple(names) == TIP_FORCE:
        ax.set_ylabel("end-effector force [N]")
        ax.set_title("Cartesian forces on the end effector along the cycle (Fig. 6)")
    else:
        ax.set_ylabel("input [N or N m]")
        ax.set_title("The inputs of (3) along the cycle (Fig. 6)")
    legend_below(fig)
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
    fig, ((ax,),) = new_figure(FULL, 4.6)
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
    legend_below(fig, ncol=4)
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
    fig, ((top,), (bottom,)) = new_figure(FULL, 4.2, rows=2, sharex=True)
    for i, name in enumerate(active):
        top.plot(t[keep], steady(q[keep, names.index(name)]), color=f"C{i}", lw=1.5, label=name)
        bottom.step(t[keep], u[keep, i], where="post", color=f"C{i}", ls="--", lw=1.5, label=f"u{i + 1} ({name})")
    top.set_ylabel(label("q_a", "/".join(sorted({units[a] for a in active if units[a]}))))
    bottom.set_ylabel(label("u", "/".join(sorted({derivative_unit(units[a], 2) for a in active if units[a]}))))
    bottom.set_xlabel("time t [s]")
    top.set_title(f"Phase 1: q_a to its goal in T1 = {number(phase1_time)} s")
    legend_below(fig, ncol=4)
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

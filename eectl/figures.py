"""The report's figures (the equivalents of Figs. 3-7 and the controllability maps) as SVG text.

matplotlib enters eectl here, through its object API only (``Figure`` with the
Agg canvas, no pyplot state).  Every function takes the typed results of
`eectl.results` or numpy arrays (the sampled trajectory, the maps of `eectl.maps`)
and returns the SVG text of one figure.  The output is deterministic:
``svg.hashsalt`` is fixed, no date is written, and element ids carry a
per-figure prefix so that several figures can be inlined in one HTML page.

Units are given per coordinate (``"m"``, ``"rad"`` or ``""`` when the robot
file does not say, as for explicit models); forces are in N.
"""

from __future__ import annotations

import io
import re

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import ListedColormap, TwoSlopeNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from eectl.results import SteerResult

#: Fixed settings under which every figure is drawn (deterministic ids, real text).
STYLE = {
    "svg.hashsalt": "eectl-report",
    "svg.fonttype": "none",
    "font.family": "DejaVu Sans",
    "font.size": 9,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
}
CORNERS = "ABCD"


def label(name: str, unit: str, suffix: str = "") -> str:
    """An axis label: the quantity, then its unit in brackets (omitted when unknown)."""
    return f"{name} [{unit}{suffix}]" if unit else f"{name} (units of the robot file)"


def derivative_unit(unit: str, order: int) -> str:
    if not unit:
        return ""
    return f"{unit}/s" if order == 1 else f"{unit}/s²"


def _new(width=6.4, height=3.6, rows=1, cols=1, **kwargs):
    fig = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False, **kwargs)
    return fig, axes


def to_svg(draw, prefix: str) -> str:
    """Run ``draw()`` -> Figure under STYLE and return its SVG text, ids prefixed."""
    with matplotlib.rc_context(STYLE):
        fig = draw()
        buffer = io.StringIO()
        fig.savefig(buffer, format="svg", metadata={"Date": None, "Creator": "eectl (matplotlib)"})
    text = buffer.getvalue()
    text = re.sub(r'id="([^"]+)"', rf'id="{prefix}-\1"', text)
    text = re.sub(r"url\(#([^)]+)\)", rf"url(#{prefix}-\1)", text)
    return re.sub(r'xlink:href="#([^"]+)"', rf'xlink:href="#{prefix}-\1"', text)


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


def rectangular_path(steer: SteerResult, units: dict) -> str:
    """Fig. 3: the rectangular path of every cycle in the q_a plane, corners A-D (a skewed cycle: its loop)."""
    active = steer.active
    origin = [steer.after_phase1_q[steer.coordinates.index(x)] for x in active]

    def draw():
        fig, ((ax,),) = _new(5.0, 4.2)
        for number, cycle in enumerate(steer.cycles):
            colour, amplitudes = f"C{number % 10}", f"U = ({cycle.U[0]:.4g}, {cycle.U[1]:.4g})"
            if cycle.skew != 1.0:  # q_a1 and q_a2 move together for a while: the loop cuts two corners
                path, style, name = skewed_loop(origin, cycle), "--", f"cycle {number + 1} (skewed {cycle.skew:g})"
                arrows = [(path[len(path) // 4], path[len(path) // 4 + 1])]
            else:
                corners = rectangle_corners(origin, [cycle.sides[x] for x in active])
                path, style, name = np.vstack([corners, corners[:1]]), "-", f"cycle {number + 1}"
                arrows = [(a + 0.45 * (b - a), a + 0.55 * (b - a)) for a, b in zip(path, path[1:])]
            ax.plot(path[:, 0], path[:, 1], style, lw=1.6, color=colour, label=f"{name}: {amplitudes}")
            for tail, head in arrows:
                ax.annotate("", xy=head, xytext=tail, arrowprops={"arrowstyle": "->", "color": colour, "lw": 1.4})
            if cycle.skew != 1.0:
                continue
            if number == 0:
                centre = corners.mean(axis=0)
                for name, point in zip(CORNERS, corners):
                    away = np.sign(point - centre)
                    ax.annotate(
                        name,
                        point,
                        xytext=(8 * away[0], 8 * away[1]),
                        textcoords="offset points",
                        ha="center",
                        va="center",
                        fontweight="bold",
                    )
        ax.plot(*origin, "ko", ms=4)
        ax.set_xlabel(label(active[0], units[active[0]]))
        ax.set_ylabel(label(active[1], units[active[1]]))
        ax.set_title("Rectangular path in the $q_a$ plane (Fig. 3)")
        ax.margins(0.15)
        ax.legend(loc="best", fontsize=8)
        return fig

    return to_svg(draw, "fig3")


# ---------------------------------------------------------------------------- Fig. 4


def velocity_change_curve(steer: SteerResult, units: dict) -> str:
    """Fig. 4: change of q_b' after one cycle against U2 (U1 of the first cycle), U2* marked."""
    curve = steer.velocity_curve
    (b,), a2 = steer.passive, steer.active[1]
    target = steer.cycles[0].velocity_change

    def draw():
        fig, ((ax,),) = _new(5.6, 3.6)
        change = np.array(curve.velocity_change, dtype=float)  # None (near the singular set) -> gap
        ax.plot(curve.U2, change, "-", color="C0", lw=1.6, label=f"one cycle, U1 = {curve.U1:.4g}")
        ax.axhline(target, color="C3", ls="--", lw=1, label=f"required change {target:.4g}")
        ax.plot([curve.U2_star], [target], "o", color="C3", ms=6)
        ax.annotate(
            f"U2* = {curve.U2_star:.4g}",
            (curve.U2_star, target),
            xytext=(10, -14),
            textcoords="offset points",
            color="C3",
        )
        ax.axhline(0, color="k", lw=0.6)
        ax.set_xlabel(label("U2", units[a2] and derivative_unit(units[a2], 2)))
        ax.set_ylabel(label(f"change of d{b} after one cycle", units[b] and derivative_unit(units[b], 1)))
        ax.set_title(f"Velocity change of {b} against U2 (Fig. 4)")
        ax.legend(loc="best", fontsize=8)
        return fig

    return to_svg(draw, "fig4")


# ---------------------------------------------------------------------------- Figs. 5, 6


def _shade(ax, windows):
    for number, (t0, t1) in enumerate(windows):
        ax.axvspan(t0, t1, color="0.5" if number % 2 else "0.75", alpha=0.12, lw=0)


def joint_variables(t, q, names, units, window, prefix="fig5", title="Joint variables along the cycle (Fig. 5)"):
    """Fig. 5: each joint variable against time over ``window`` = (t0, t1).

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

    def draw():
        fig, axes = _new(6.4, 1.5 + 1.25 * len(names), rows=len(names), sharex=True)
        for i, (ax,) in enumerate(axes):
            ax.plot(t[keep], q[keep, i], color=f"C{i}", lw=1.5)
            ax.set_ylabel(label(names[i], units[names[i]]))
        axes[-1][0].set_xlabel("time t [s]")
        axes[0][0].set_title(title)
        return fig

    return to_svg(draw, prefix)


def forces(t, F, window, cycle_windows=()):
    """Fig. 6: the end-effector forces Fx, Fy of (7) against time over ``window``.

    t : (k,); F : (k, 2).
    """
    t, F = np.asarray(t), np.asarray(F)
    keep = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)

    def draw():
        fig, ((ax,),) = _new(6.4, 3.2)
        _shade(ax, cycle_windows)
        ax.plot(t[keep], F[keep, 0], color="C0", lw=1.5, label="Fx")
        ax.plot(t[keep], F[keep, 1], color="C1", lw=1.5, label="Fy")
        ax.set_xlabel("time t [s]")
        ax.set_ylabel("end-effector force [N]")
        ax.set_title("Cartesian forces on the end effector along the cycle (Fig. 6)")
        ax.legend(loc="best", fontsize=8)
        return fig

    return to_svg(draw, "fig6")


# ---------------------------------------------------------------------------- Fig. 7


def stroboscopic(frames, path, corners, unit="m"):
    """Fig. 7: the arm at a few instants, the end-effector path and A'-E'.

    Parameters
    ----------
    frames : list of ndarray, each (p, 2)
        Base, link origins and tip at one instant (empty for explicit models).
    path : ndarray, (k, 2)
        The end-effector position along the motion.
    corners : ndarray, (5, 2)
        Images of A, B, C, D and A again (A'..E').
    """
    path, corners = np.asarray(path), np.asarray(corners)

    def draw():
        fig, ((ax,),) = _new(5.6, 4.6)
        for number, frame in enumerate(frames):
            frame = np.asarray(frame)
            shade = 0.25 + 0.55 * number / max(1, len(frames) - 1)
            ax.plot(frame[:, 0], frame[:, 1], "-o", color=str(round(1 - shade, 3)), lw=1.2, ms=2.5)
        ax.plot(path[:, 0], path[:, 1], "-", color="C3", lw=1.6, label="end-effector path")
        ax.plot(corners[:, 0], corners[:, 1], "s", color="C3", ms=4)
        for name, point in zip(("A'", "B'", "C'", "D'", "E'"), corners):
            ax.annotate(name, point, xytext=(6, 6), textcoords="offset points", color="C3", fontweight="bold")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel(label("x", unit))
        ax.set_ylabel(label("y", unit))
        title = (
            "Stroboscopic arm motion along the cycle (Fig. 7)"
            if len(frames)
            else "End-effector path along the cycle (Fig. 7; no link geometry in an explicit model)"
        )
        ax.set_title(title)
        ax.legend(loc="best", fontsize=8)
        return fig

    return to_svg(draw, "fig7")


# ---------------------------------------------------------------------------- phase 1 and whole motion


def phase1(t, q, u, names, units, active, phase1_time):
    """Phase 1 (time-optimal bang-bang on each q_a): q_a and u against time.

    t : (k,); q : (k, n); u : (k, m); active : names of q_a.
    """
    t, q, u = np.asarray(t), np.asarray(q), np.asarray(u)
    keep = t <= phase1_time + 1e-9

    def draw():
        fig, ((top,), (bottom,)) = _new(6.4, 4.4, rows=2, sharex=True)
        for i, name in enumerate(active):
            top.plot(t[keep], q[keep, names.index(name)], color=f"C{i}", lw=1.5, label=name)
            bottom.step(t[keep], u[keep, i], where="post", color=f"C{i}", lw=1.5, label=f"u{i + 1}")
        top.set_ylabel(label("q_a", "/".join(sorted({units[a] for a in active if units[a]}))))
        bottom.set_ylabel(label("u", "/".join(sorted({derivative_unit(units[a], 2) for a in active if units[a]}))))
        bottom.set_xlabel("time t [s]")
        top.set_title(f"Phase 1: q_a to its goal in T1 = {phase1_time:.4g} s")
        top.legend(loc="best", fontsize=8)
        bottom.legend(loc="best", fontsize=8)
        return fig

    return to_svg(draw, "phase1")


def whole_motion(t, q, names, units, phase1_time):
    """The whole motion (phase 1, then phase 2) of every joint variable."""
    return joint_variables(
        t,
        q,
        names,
        units,
        (float(np.min(t)), float(np.max(t))),
        prefix="whole",
        title=f"The whole motion (phase 1 ends at T1 = {phase1_time:.4g} s)",
    )


# ---------------------------------------------------------------------------- controllability maps

_STATE_COLOURS = ListedColormap(["#d9534f", "#5cb85c", "#444444"])  # fails, holds, singular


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


def condition26_map(maps: dict, j: int, k: int, units: dict, title: str, exceptional=None) -> str:
    """Where (26) holds with the pair (j, k), fails, or the model is singular, over the grid.

    ``maps`` is `grid_maps` as plain data: ``coordinates``, ``axes``,
    ``singular``, ``holds`` {"j,k": mask} and ``det_psi``.  ``exceptional``, (equation, psi_jk
    on the grid), draws the exceptional set psi_jk = 0 as a curve (a line in 1-D).
    """
    state = _state_grid(maps, j, k)
    coords, axes = maps["coordinates"], [np.asarray(a) for a in maps["axes"]]

    def draw():
        fig, ((ax,),) = _new(4.6, 3.9 if len(coords) == 2 else 2.4)
        legend = [Patch(color=_STATE_COLOURS(i), label=s) for i, s in enumerate(["fails", "holds", "singular"])]
        if len(coords) == 2:
            ax.imshow(state.T, cmap=_STATE_COLOURS, vmin=0, vmax=2, **_image(axes))
            ax.set_ylabel(label(coords[1], units[coords[1]]))
            ax.grid(False)
        elif len(coords) == 1:
            ax.scatter(axes[0], np.zeros_like(axes[0]), c=state, cmap=_STATE_COLOURS, vmin=0, vmax=2, marker="|", s=400)
            ax.set_yticks([])
        if exceptional is not None:
            legend.append(_exceptional_set(ax, coords, axes, *exceptional))
        ax.set_xlabel(label(coords[0], units[coords[0]]) if coords else "(constant over q)")
        ax.set_title(title, fontsize=9)
        ax.legend(handles=legend, loc="upper center", bbox_to_anchor=(0.5, -0.18), ncol=2, fontsize=8)
        return fig

    return to_svg(draw, f"c26-{title_id(title)}")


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


def det_psi_map(maps: dict, units: dict, title: str) -> str:
    """det Psi (m = 2) over the grid: < 0 where Psi is indefinite (the input-change test), singular set in grey."""
    det = np.asarray(maps["det_psi"], float)
    coords, axes = maps["coordinates"], [np.asarray(a) for a in maps["axes"]]
    finite = det[np.isfinite(det)]
    # a symmetric-log-like display: sign(x) log(1 + |x| / s) with s the median magnitude
    s = float(np.median(np.abs(finite))) if finite.size and np.any(finite) else 1.0
    s = s if s > 0 else 1.0
    shown = np.sign(det) * np.log10(1 + np.abs(det) / s)

    def draw():
        fig, ((ax,),) = _new(4.6, 3.9 if len(coords) == 2 else 2.4)
        if len(coords) == 2:
            lim = float(np.nanmax(np.abs(shown))) if np.isfinite(shown).any() else 1.0
            cmap = matplotlib.colormaps["RdBu_r"].with_extremes(bad="#444444")
            mesh = ax.imshow(
                np.ma.masked_invalid(shown).T, cmap=cmap, norm=TwoSlopeNorm(0, -(lim or 1), lim or 1), **_image(axes)
            )
            if np.nanmin(det) < 0 < np.nanmax(det):
                ax.contour(axes[0], axes[1], np.ma.masked_invalid(det).T, levels=[0], colors="k", linewidths=0.8)
            fig.colorbar(mesh, ax=ax, label=f"sign(det Ψ)·log10(1 + |det Ψ|/{s:.2g})")
            ax.set_ylabel(label(coords[1], units[coords[1]]))
            ax.grid(False)
        elif len(coords) == 1:
            ax.plot(axes[0], shown, "-", color="C0", lw=1.4)
            ax.axhline(0, color="k", lw=0.6)
            for x in axes[0][~np.isfinite(det)]:
                ax.axvline(x, color="#444444", lw=1.2, alpha=0.7)
            ax.set_ylabel(f"sign(det Ψ)·log10(1 + |det Ψ|/{s:.2g})")
        ax.set_xlabel(label(coords[0], units[coords[0]]) if coords else "(constant over q)")
        ax.set_title(title, fontsize=9)
        return fig

    return to_svg(draw, f"dpsi-{title_id(title)}")


def title_id(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower()[:40]

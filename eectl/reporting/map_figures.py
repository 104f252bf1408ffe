"""The report's controllability maps: condition (26) and det Psi over the configurations.

Drawn from the numbers of `eectl.reporting.maps`, with the drawing conventions of
`eectl.reporting.figures` (print size, deterministic SVG).
"""

from __future__ import annotations

import matplotlib
import numpy as np
from matplotlib.colors import ListedColormap, SymLogNorm
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from eectl.reporting.figures import (
    HALF,
    STATE_COLOURS,
    STATE_MAP,
    drawn,
    label,
    legend_below,
    new_figure,
    number,
    steady,
)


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
    fig, ((ax,),) = new_figure(HALF, 3.5)
    legend = [Patch(color=c, label=s) for c, s in zip(STATE_COLOURS, ["fails", "holds", "singular"])]
    holds = 100 * float(np.mean(state == 1))
    if len(coords) == 2:
        ax.imshow(state.T, cmap=STATE_MAP, vmin=0, vmax=2, **_image(axes))
        ax.set_ylabel(label(coords[1], units[coords[1]]))
        ax.grid(False)
    elif len(coords) == 1:
        _state_bands(ax, axes[0], state)
        (a, b) = sorted((j, k))
        jj, jk = (np.array(maps["psi"][key], dtype=float) for key in (f"{j},{j}", f"{a},{b}"))
        ax.plot(axes[0], np.where(np.isfinite(jj), steady(np.nan_to_num(jj)), np.nan), "-", lw=1.5)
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
    legend_below(fig, legend, ncol=3)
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
    fig, ((ax,),) = new_figure(HALF, 3.5)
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

"""The report's figures: which ones a robot gets, drawn (`eectl.reporting.figures`), captioned.

`figures` draws every figure of a report in the page's order, as `Plot` (SVG, PDF, caption);
`figure_files` names their files.  `eectl.reporting.render` puts them on the page.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eectl.analysis.forked import forked_map, workers
from eectl.defaults import TIP_FORCE
from eectl.reporting import figures as fig
from eectl.reporting import map_figures, study_figures, typeset
from eectl.store.results import Analysis, Replanning, SteerResult


def replan_of(steer: SteerResult | None) -> Replanning | None:
    """The re-planning of a plan run re-planned on a plant, else None."""
    return steer.execution.replan if steer is not None and steer.execution is not None else None


@dataclass(frozen=True)
class Plot:
    """One figure of the report: its SVG (inline in the page, and ``<name>.svg``), ``<name>.pdf``
    and its caption, the one the page, the caption file and the figure files share."""

    svg: str
    pdf: bytes
    caption: str


def figures(analysis: Analysis, steer: SteerResult | None, data, repro=None, beyond=None) -> dict:
    """Every figure of the report, by name (its file name without extension), in the page's order.

    Also ``animation`` (SVG markup of the whole motion, HTML only) when there is a plan with link
    geometry; it has no file.  ``beyond`` (`Beyond`) adds the figures of Sect. 5.
    """
    out, drawn = {}, []

    def add(name, figure, caption):
        out[name] = None  # its place in the page's order; drawn below
        drawn.append((name, figure, caption))

    _model_figures(analysis, steer, data, repro, add, out)
    if beyond:
        _beyond_figures(steer, beyond, add)
    for (name, _, caption), files in zip(drawn, _svgs_and_pdfs([(name, figure) for name, figure, _ in drawn])):
        out[name] = Plot(*files, caption)
    return out


def _svgs_and_pdfs(figures) -> list:
    """`figures.svg_and_pdf` of each (name, matplotlib figure): in forked workers where there are
    cores to spare (`forked.workers`; drawing is most of a report's time after the PDF), else one
    after another."""

    def draw(i):
        name, figure = figures[i]
        return fig.svg_and_pdf(figure, name)

    processes = workers(len(figures))
    if processes > 1:
        return forked_map(draw, range(len(figures)), processes)[0]
    return [draw(i) for i in range(len(figures))]


def _beyond_figures(steer, beyond, add) -> None:
    """The figures of Sect. 5: the re-planned run, the Monte Carlo histogram, the sweep's map."""
    replan = replan_of(steer)
    if replan:
        add(
            "replan",
            study_figures.replan_history(replan.history, replan.open_loop_error, replan.tolerance),
            f"Re-planning on the plant {beyond.plant}: the distance |(q − q_d, q̇)| to the goal at rest after each "
            "stretch (phase 1 or a cycle), each planned on the model from the measured state, on a log scale; "
            "the dashed line is the open-loop plan's miss on the same plant, the dotted one the tolerance.",
        )
    robust = beyond.robustness
    if robust is not None:
        add(
            "robustness",
            study_figures.robustness_histogram(robust),
            f"Final errors |(q − q_d, q̇)| of the file's task on {robust.trials} plants whose {len(robust.factors)} "
            f"link masses, inertias and lengths are each times a factor uniform in [{1 - robust.perturb:g}, "
            f"{1 + robust.perturb:g}] (seed {robust.seed}): the plan run open loop, and re-planned after every "
            "stretch; log scale, the dotted line is the tolerance.",
        )
    swept = beyond.sweep
    if swept is not None:
        ranges = ", ".join(f"{name} from {v[0]:g} to {v[-1]:g}" for name, v in swept.parameters)
        add(
            "sweep",
            study_figures.sweep_map(swept),
            f"Condition (26) over the parameters ({ranges}): for each choice of q_b, the share of a "
            f"{swept.points_per_coordinate}-point grid of ({', '.join(swept.grid_coordinates)}) where it holds, "
            "computed numerically from one derivation with the swept parameters as symbols.",
        )


def _model_figures(analysis, steer, data, repro, add, out) -> None:
    """The sketch, the maps of Sect. 2 and the figures of the plan (Sect. 3), into ``out``."""
    units = data["units"]

    sketch = data.get("sketch")
    if sketch:
        where = "the start of the plan" if steer is not None else "a configuration inside the joint ranges"
        add(
            "sketch",
            fig.robot_sketch(sketch, data["unit_xy"]),
            f"The robot at {where} (the equivalent of the paper's Figs. 1–2): the base (hatched), the links, "
            "revolute joints (circles), prismatic joints (blocks) and the end effector (red dot). The arrows show "
            "the positive sense of each coordinate: a slide, or an angle from the dashed line where it is 0."
            + (
                " Joints with a motor are filled, free joints drawn dashed."
                if any("actuated" in j for j in sketch["joints"])
                else ""
            ),
        )
    for part in analysis.admissible:
        key = ",".join(part.passive)
        maps, stlc = data["maps"].get(key), part.stlc
        if maps is None or not stlc.available:
            continue
        if maps["det_psi"] is not None:  # JSON null -> NaN where the model is singular
            maps = {**maps, "det_psi": np.array(maps["det_psi"], dtype=float)}
        j, k = stlc.j, stlc.k
        exceptional = None
        if stlc.exceptional_set:  # the zeros of psi_jk off the singular set
            exceptional = (stlc.exceptional_set, np.array(maps["psi"][f"{min(j, k)},{max(j, k)}"], dtype=float))
        over = f"over the grid of ({', '.join(maps['coordinates'])})" if maps["coordinates"] else "(constant over q)"
        curves = (
            f" The curves are ψ{j}{j} and ψ{min(j, k)}{max(j, k)} of (27) at q̇ = 0; their axis is cut at 1.3 times "
            "the 90th percentile of |ψ| (they blow up at the singular set)."
            if len(maps["coordinates"]) == 1
            else ""
        )
        name = "map26_" + key.replace(",", "_")
        add(
            name,
            map_figures.condition26_map(maps, j, k, units, f"(26), j = {j}, k = {k}, q_b = {key}", exceptional),
            f"Condition (26) of Prop. 3 with j = {j}, k = {k} for q_b = ({key}), {over}: holds (green: ψ{j}{j} = 0 "
            f"and ψ{min(j, k)}{max(j, k)} ≠ 0), fails (red), model singular (grey); it holds on "
            f"{100 * stlc.fraction_holds:.4g} % of the grid.{curves}",
        )
        if maps["det_psi"] is not None:
            negative = 100 * map_figures.negative_fraction(maps["det_psi"])
            add(
                "detpsi_" + key.replace(",", "_"),
                map_figures.det_psi_map(maps, units, f"det Ψ (input change), q_b = {key}"),
                f"det Ψ (m = 2) for q_b = ({key}) on a symmetric log scale (linear near 0, logarithmic beyond; "
                f"ticks in units of det Ψ): blue where det Ψ < 0, i.e. Ψ indefinite, so that (26) holds after an "
                f"input change u = T v; red where det Ψ > 0; black line det Ψ = 0; grey: model singular. "
                f"det Ψ < 0 on {negative:.4g} % of the grid.",
            )
    if steer is None:
        return
    columns = steer.trajectory()
    names = steer.coordinates
    t = columns["t"]
    q = np.column_stack([columns[x] for x in names])
    F = np.column_stack([columns[x] for x in steer.inputs])
    u = np.column_stack([columns[f"u{i + 1}"] for i in range(len(steer.active))])
    T1 = steer.phase1_time
    cycle_windows = [(c.t0, c.t0 + c.duration) for c in steer.cycles]
    phase2 = (cycle_windows[0][0], cycle_windows[-1][1]) if cycle_windows else (T1, steer.total_time)
    a1, a2 = steer.active
    if T1 > 0:
        add(
            "phase1",
            fig.phase1(t, q, u, names, units, steer.active, T1),
            "Phase 1: the active joints brought to their goal by the time-optimal bang-bang law.",
        )
        add("whole", fig.whole_motion(t, q, names, units, T1), "The whole motion, phase 1 then phase 2.")
    if steer.cycles:
        add("fig3", fig.rectangular_path(steer, units), _fig3_caption(steer))
        add("fig4", fig.velocity_change_curve(steer, units), _fig4_caption(analysis, steer, repro))
    add(
        "fig5",
        fig.joint_variables(t, q, names, units, phase2),
        "Fig. 5 equivalent: the joint variables along phase 2, on the full model (3); a variable constant "
        f"within {fig.NOISE:g} (relative) is drawn constant.",
    )
    add(
        "fig6",
        fig.forces(t, F, steer.inputs, phase2, cycle_windows),
        f"Fig. 6 equivalent: {_inputs_phrase(steer.inputs)} of (7) along phase 2 (cycles shaded).",
    )
    arm = data["arm"]
    if arm and arm["corners"]:
        joints = sketch["joints"] if sketch else []
        frame_times = np.linspace(cycle_windows[0][0], cycle_windows[0][1], len(arm["frames"])) if arm["frames"] else []
        drawing = (
            f"the arm at {len(arm['frames'])} instants of the first cycle (coloured by time; circles: revolute "
            "joints, squares: prismatic joints, triangle: the base), "
            if arm["frames"]
            else "(an explicit model has no link geometry) "
        )
        add(
            "fig7",
            fig.stroboscopic(
                arm["frames"], np.array(arm["path"]), np.array(arm["corners"]), data["unit_xy"], joints, frame_times
            ),
            f"Fig. 7 equivalent: {drawing}the end-effector path and A′–E′, the images of the corners A, B, C, D "
            "and A again.",
        )
        if arm["motion"]["frames"]:
            out["animation"] = fig.animation(arm["motion"], joints, data["unit_xy"])


def _fig3_caption(steer: SteerResult) -> str:
    a1, a2 = steer.active
    text = (
        f"Fig. 3 equivalent: the rectangular path in the q_a plane, corners A–D (AB and CD move {a1}, "
        f"BC and DA move {a2})."
    )
    for number, cycle in enumerate(steer.cycles):
        for i in range(len(steer.active)):
            if abs(cycle.sides[i]) <= 1e-9 * max(1.0, *map(abs, cycle.sides)):
                text += f" Cycle {number + 1}: U{i + 1} = 0, the cycle moves only {steer.active[1 - i]} (A = B, C = D)."
    return text


def _fig4_caption(analysis: Analysis, steer: SteerResult, repro) -> str:
    """Fig. 4's caption: its range, where it has no value and why, and its size beside the paper's."""
    curve = steer.velocity_curve
    (b,) = steer.passive
    U2 = np.asarray(curve.U2)
    change = np.array(curve.velocity_change, dtype=float)
    text = (
        f"Fig. 4 equivalent: change of d{b}/dt after one cycle against U2 over |U2| ≤ {fig.number(max(abs(U2)))} "
        f"(U1 = {fig.number(curve.U1)} of the first cycle), from the state after phase 1; U2* marked."
    )
    missing = U2[~np.isfinite(change)]
    if missing.size:
        singular = analysis.partition(",".join(steer.passive)).rank_condition.equation
        text += (
            f" No value for U2 from {fig.number(missing.min())} to {fig.number(missing.max())} (shaded): "
            "there the cycle "
            f"passes within 10⁻³ (normalized |det (5)|) of the singular set {typeset.readable(singular)} of the input "
            "transformation, where u of (8) needs unbounded forces."
        )
    printed = [r for r in (repro or {}).get("sect61", []) if r["id"] == "ppr.fig4.max_velocity_change"]
    if printed and np.isfinite(change).any():
        largest, paper = float(np.nanmax(np.abs(change))), printed[0]["printed"]
        if abs(largest / paper - 2) < 0.2:
            text += (
                f" Its largest |change|, {fig.number(largest, digits=3)} at |U2| = {fig.number(max(abs(U2)))}, "
                "is twice the "
                f'paper\'s "about {paper:g}": in eectl both sides BC and DA change d{b}/dt by the same amount (DA '
                "is BC run backwards in time); the paper's value is that of one side, or that of the whole cycle "
                "with a central inertia m ℓ²/6 of link 3 (robots/ppr_sect61_variant.toml); see Sect. 4."
            )
        else:
            text += f" Its largest |change| is {fig.number(largest, digits=3)} (the paper's Fig. 4: about {paper:g})."
    return text


def figure_files(robot: str, plots: dict) -> dict:
    """``<name>.svg`` and ``<name>.pdf`` of every figure, and ``figures.md``: each file with its caption."""
    files, lines = {}, [f"# Figures of the eectl report on {robot}", ""]
    for name, plot in plots.items():
        if isinstance(plot, Plot):
            files[f"{name}.svg"], files[f"{name}.pdf"] = plot.svg.encode(), plot.pdf
            lines += [f"## `{name}.svg`, `{name}.pdf`", "", plot.caption, ""]
    files["figures.md"] = "\n".join(lines).encode()
    return files


def _inputs_phrase(inputs) -> str:
    """The inputs in words: the paper's end-effector forces F, or the file's inputs by name."""
    return "the end-effector forces F" if tuple(inputs) == TIP_FORCE else "the inputs " + ", ".join(inputs)

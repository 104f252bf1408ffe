"""eectl.reporting.figures: every figure renders from plain data, deterministically, with labelled axes, and no
text of a figure overlaps another (a title, an axis label, a tick label, a legend entry, an annotation)."""

import dataclasses
import html
import re
from pathlib import Path

import matplotlib
import numpy as np
import pytest
from layout import assert_laid_out, drawn_texts, overlaps
from matplotlib.text import Text

from eectl.pipeline import cached_analysis, cached_steer
from eectl.reporting import figures, map_figures
from eectl.reporting.figure_set import Plot, figure_files
from eectl.reporting.figure_set import figures as report_figures
from eectl.reporting.maps import figure_data

ROOT = Path(__file__).resolve().parent.parent
PPR = ROOT / "robots" / "ppr.toml"
PRR = ROOT / "robots" / "prr.toml"


@pytest.fixture(scope="module")
def robots(tmp_path_factory):
    """Analysis, plan and figure data of the PPR's Sect. 6.1 task and of the PRR's, and a PPR plan
    with a phase 1 (one shared cache)."""
    out = {}
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("EECTL_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
        for name, path in (("ppr", PPR), ("prr", PRR)):
            analysis = cached_analysis(path, grid=101, passive=None, symbolic=False)
            steer = cached_steer(path)
            out[name] = {"analysis": analysis, "steer": steer, "data": figure_data(path, analysis, steer)}
        out["ppr"]["phase1"] = cached_steer(PPR, start=(0.3, 0.5, 0.2), start_velocity=(0.0, 0.05, 0.0))
    return out


@pytest.fixture(scope="module")
def ppr(robots):
    return {**robots["ppr"]}


def _texts(svg):
    texts = re.findall(r"<text[^>]*>([^<]*)</text>", svg) + re.findall(r"<!-- (.*?) -->", svg)
    return html.unescape(" ".join(texts))


def _with_zero_U1(steer):
    """The plan with its cycle's U1 set to 0: the rectangle of Fig. 3 collapses to a segment along q_a2."""
    cycles = tuple(dataclasses.replace(c, U=(0.0, c.U[1])) for c in steer.cycles)
    return dataclasses.replace(steer, cycles=cycles)


def _figures_of(robot):
    """Every figure function on one robot's data: name -> (draw, texts it must show)."""
    steer, data, units = robot["steer"], robot["data"], robot["data"]["units"]
    columns = steer.trajectory()
    names = steer.coordinates
    t, q = columns["t"], np.column_stack([columns[x] for x in names])
    F = np.column_stack([columns["Fx"], columns["Fy"]])
    arm, (a1, a2), (b,) = data["arm"], steer.active, steer.passive
    times = np.linspace(0, steer.cycles[0].duration, len(arm["frames"]))
    drawn = {
        "sketch": (lambda: figures.robot_sketch(data["sketch"]), ["base", "end effector", *names, "x [m]"]),
        "fig3": (lambda: figures.rectangular_path(steer, units), [f"{a1} [", f"{a2} [", "A", "B", "C", "D"]),
        "fig3-U1=0": (
            lambda: figures.rectangular_path(_with_zero_U1(steer), units),
            ["A = B", "C = D", f"U1 = 0: the cycle moves only {a2}"],
        ),
        "fig4": (lambda: figures.velocity_change_curve(steer, units), ["U2 [rad/s²]", f"d{b}/dt [m/s]", "U2*"]),
        "fig5": (lambda: figures.joint_variables(t, q, names, units, (0, 8)), [*names, "time t [s]"]),
        "fig6": (lambda: figures.forces(t, F, ("Fx", "Fy"), (0, 8)), ["Fx", "Fy", "[N]", "time t [s]"]),
        "fig7": (
            lambda: figures.stroboscopic(
                arm["frames"], np.array(arm["path"]), np.array(arm["corners"]), "m", data["sketch"]["joints"], times
            ),
            ["x [m]", "y [m]", "A'", "base", "revolute joint", "time t of the arm drawing [s]"],
        ),
        "fig7-explicit": (
            lambda: figures.stroboscopic([], np.array(arm["path"]), np.array(arm["corners"]), ""),
            ["x (units of the robot file)", "explicit model"],
        ),
    }
    if "phase1" in robot:
        s1 = robot["phase1"]
        c1 = s1.trajectory()
        q1, u1 = np.column_stack([c1[x] for x in names]), np.column_stack([c1["u1"], c1["u2"]])
        drawn["phase1"] = (
            lambda: figures.phase1(c1["t"], q1, u1, names, units, s1.active, s1.phase1_time),
            ["Phase 1", "time t [s]", "u1 (q1)", "q_a"],
        )
        drawn["whole"] = (
            lambda: figures.whole_motion(c1["t"], q1, names, units, s1.phase1_time),
            ["whole motion", "q2 [m]"],
        )
    for part in robot["analysis"].admissible:
        (key,), stlc = part.passive, part.stlc
        maps = data["maps"][key]
        detpsi = {**maps, "det_psi": np.array(maps["det_psi"], dtype=float)}
        coordinate = maps["coordinates"][0]
        drawn[f"map26-{key}"] = (
            lambda maps=maps, stlc=stlc, key=key: map_figures.condition26_map(
                maps, stlc.j, stlc.k, units, f"(26) q_b = {key}"
            ),
            [f"{coordinate} [", "holds", "singular", "% of the grid"],
        )
        drawn[f"detpsi-{key}"] = (
            lambda maps=detpsi, key=key: map_figures.det_psi_map(maps, units, f"det Psi q_b = {key}"),
            [f"{coordinate} [", "symmetric log scale", "det Ψ < 0 on"],
        )
    return drawn


def _cases():
    names = ["sketch", "fig3", "fig3-U1=0", "fig4", "fig5", "fig6", "fig7", "fig7-explicit"]
    names += [f"{kind}-{x}" for kind in ("map26", "detpsi") for x in ("q1", "q2", "q3")]
    return [(robot, x) for robot in ("ppr", "prr") for x in names] + [("ppr", "phase1"), ("ppr", "whole")]


@pytest.mark.parametrize(("robot", "name"), _cases())
def test_no_text_overlaps_another_or_leaves_the_figure(robots, robot, name):
    """The legend off the axis labels, Fig. 3's corner labels apart when a side has length 0, det Psi's
    label inside the figure, Fig. 7's labels: no two drawn texts share a pixel."""
    draw, _ = _figures_of(robots[robot])[name]
    assert_laid_out(draw(), f"{robot} {name}")


def test_the_overlap_check_sees_an_overlap():
    """The check above is not vacuous: a legend put on the x label, as the 1-D maps had it, is caught."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3, 2))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1], label="a long legend entry")
    ax.set_xlabel("q3 [rad]")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.05))
    assert overlaps(drawn_texts(fig)[0])


@pytest.mark.parametrize(("robot", "name"), _cases())
def test_figure_renders_deterministically_with_labels(robots, robot, name):
    draw, labels = _figures_of(robots[robot])[name]
    first, second = figures.svg(draw(), name), figures.svg(draw(), name)
    assert first.startswith("<?xml") and "<svg" in first
    assert first == second, "the same data must give the same SVG bytes"
    assert "<dc:date>" not in first
    shown = _texts(first)
    for text in labels:
        assert text in shown, f"{text!r} missing from the labels of {name}"


def test_figures_are_sized_for_the_page_with_fonts_of_8_pt(robots):
    """At print size (the A4 text width is ~17 cm) no figure is wider, and no text is below 8 pt."""
    for name, (draw, _) in _figures_of(robots["ppr"]).items():
        fig = draw()
        assert fig.get_figwidth() * 2.54 <= 17.0, name
        sizes = [x.get_fontsize() for x in fig.findobj(Text) if x.get_text().strip()]
        assert min(sizes) >= 8, (name, min(sizes))


def test_fig5_draws_a_constant_coordinate_constant():
    """A coordinate that moves by rounding noise (4e-16) is drawn as 0 on an axis of unit span, not
    on an axis labelled x1e-16; a moving one keeps its curve."""
    t = np.linspace(0, 8, 801)
    q = np.column_stack([4e-16 * np.sin(t), 0.5 * np.cos(t), 3 + 1e-17 * t])
    fig = figures.joint_variables(t, q, ["q1", "q2", "q3"], {"q1": "m", "q2": "m", "q3": "rad"}, (0, 8))
    with matplotlib.rc_context(figures.STYLE):
        fig.canvas.draw()
    for ax, value in zip(fig.axes[::2], (0.0, 3.0)):
        assert np.all(ax.lines[0].get_ydata() == value)
        assert ax.get_ylim() == pytest.approx((value - 0.5, value + 0.5))
        assert ax.yaxis.get_offset_text().get_text() == ""
        assert not any("e-" in x.get_text() or "−1" in x.get_text() for x in ax.get_yticklabels())
    assert np.ptp(fig.axes[1].lines[0].get_ydata()) == pytest.approx(1.0, abs=1e-3)


def test_fig4_shades_where_the_prr_cycle_meets_the_singular_set(robots):
    """The PRR's curve has no value for U2 <= -0.72 (the cycle crosses 4 sin q3 + sin(2 q2 + q3) = 0):
    the gap is shaded and named in the legend, and the caption says why."""
    steer = robots["prr"]["steer"]
    change = np.array(steer.velocity_curve.velocity_change, dtype=float)
    assert np.isnan(change[0]) and np.isfinite(change[-1])
    svg = figures.svg(figures.velocity_change_curve(steer, robots["prr"]["data"]["units"]), "fig4")
    assert "no value: the cycle meets the singular set" in _texts(svg)
    plots = report_figures(robots["prr"]["analysis"], steer, robots["prr"]["data"])
    assert "No value for U2 from -1 to -0.72" in plots["fig4"].caption
    assert "4·sin(q3) + sin(2·q2 + q3) = 0" in plots["fig4"].caption
    assert "required change 0" in _texts(svg)  # 5.6e-15 is rounding noise


def test_fig4_caption_gives_the_reason_its_range_is_twice_the_papers(robots):
    from eectl.reporting.reproduction import reproduction

    repro = reproduction("ppr", ROOT / "robots")
    plots = report_figures(robots["ppr"]["analysis"], robots["ppr"]["steer"], robots["ppr"]["data"], repro)
    caption = plots["fig4"].caption
    assert '0.228 at |U2| = 1, is twice the paper\'s "about 0.12"' in caption
    assert "both sides BC and DA" in caption


def test_the_prr_det_psi_map_shows_its_sign(robots):
    """Negative on 99.6 % of the grid: the title says it and every negative cell is clearly blue."""
    maps = robots["prr"]["data"]["maps"]["q1"]
    det = np.array(maps["det_psi"], dtype=float)
    assert map_figures.negative_fraction(det) == pytest.approx(0.996, abs=0.001)
    fig = map_figures.det_psi_map({**maps, "det_psi": det}, robots["prr"]["data"]["units"], "det Psi")
    assert "det Ψ < 0 on 99.62 % of the grid" in fig.axes[0].get_title()
    image = fig.axes[0].images[0]
    rgba = image.cmap(image.norm(det[np.isfinite(det) & (det < 0)]))
    assert np.all(rgba[:, 2] - rgba[:, 0] > 0.1), "a negative cell is not clearly blue"


def test_report_figures_and_their_files(robots):
    """Every figure is a Plot with a caption; the files are <name>.svg, <name>.pdf (no date) and
    figures.md, which lists each file with its caption; two renders give the same bytes."""
    robot = robots["ppr"]
    plots = report_figures(robot["analysis"], robot["steer"], robot["data"])
    names = [name for name, plot in plots.items() if isinstance(plot, Plot)]
    assert {"sketch", "fig3", "fig4", "fig5", "fig6", "fig7", "map26_q2", "detpsi_q2"} <= set(names)
    files = figure_files("PPR", plots)
    assert sorted(files) == sorted([f"{n}.svg" for n in names] + [f"{n}.pdf" for n in names] + ["figures.md"])
    captions = files["figures.md"].decode()
    for name in names:
        assert f"## `{name}.svg`, `{name}.pdf`\n\n{plots[name].caption}\n" in captions
        assert files[f"{name}.pdf"].startswith(b"%PDF") and b"/CreationDate" not in files[f"{name}.pdf"]
    again = figure_files("PPR", report_figures(robot["analysis"], robot["steer"], robot["data"]))
    assert again == files


def test_the_animation_plays_the_whole_motion_without_a_url(ppr):
    arm, joints = ppr["data"]["arm"], ppr["data"]["sketch"]["joints"]
    motion = arm["motion"]
    assert 100 <= len(motion["t"]) <= 200 and motion["t"][-1] == pytest.approx(ppr["steer"].total_time)
    svg = figures.animation(motion, joints)
    assert svg.startswith("<svg") and svg.count("<animate") >= 2 + 2 * len(joints)
    assert 'dur="8s"' in svg and "http" not in svg and "href" not in svg and "url(" not in svg
    assert len(svg) < 150_000


def test_phase1_task_has_a_phase1(ppr):
    assert ppr["phase1"].phase1_time > 0


def test_maps_of_a_two_dimensional_grid(robots):
    """The PRR's psi depend on (q2, q3): the maps are images over the plane, with the singular set marked."""
    data, analysis = robots["prr"]["data"], robots["prr"]["analysis"]
    maps = data["maps"]["q1"]
    assert maps["coordinates"] == ["q2", "q3"] and np.array(maps["singular"]).shape == (101, 101)
    # the fraction where (26) holds is the one analysis.json reports
    stlc = analysis.partition("q1").stlc
    assert np.mean(maps["holds"][f"{stlc.j},{stlc.k}"]) == pytest.approx(stlc.fraction_holds)
    det = np.array(maps["det_psi"], dtype=float)
    svg = figures.svg(map_figures.det_psi_map({**maps, "det_psi": det}, data["units"], "det Psi"), "d")
    assert "<image" in svg and "q2 [rad]" in _texts(svg)
    assert len(svg) < 200_000  # an embedded raster, not 10^4 vector cells
    svg = figures.svg(map_figures.condition26_map(maps, stlc.j, stlc.k, data["units"], "(26)"), "c")
    assert "<image" in svg and "fails" in _texts(svg)


def test_a_one_dimensional_map_is_a_curve_not_a_barcode(ppr):
    """The PPR's (26) along q3: psi_11 (zero) and psi_12 as curves over bands of the states."""
    maps, units = ppr["data"]["maps"]["q2"], ppr["data"]["units"]
    fig = map_figures.condition26_map(maps, 1, 2, units, "(26)")
    (ax,) = fig.axes
    assert len(ax.lines) == 2 and not ax.collections and not ax.images
    assert np.nanmax(np.abs(ax.lines[0].get_ydata())) == 0.0  # psi_11 = 0 identically
    assert ax.get_ylabel() == "ψ of (27) (units of the model)"


def test_the_sketch_draws_each_joint_by_type(ppr):
    """PPR: two prismatic blocks (polygons), one revolute circle, the base, an arrow per coordinate."""
    sketch = ppr["data"]["sketch"]
    assert [j["type"] for j in sketch["joints"]] == ["prismatic", "prismatic", "revolute"]
    assert sketch["q"] == [0.0, 0.5, 0.0] and sketch["points"][0] == [1.5, 2.0] and sketch["points"][-1] == [3.5, 2.5]
    assert np.allclose(sketch["directions"], [[1, 0], [0, 1], [1, 0]], atol=1e-12)
    fig = figures.robot_sketch(sketch)
    patches = fig.axes[0].patches
    kinds = [type(p).__name__ for p in patches]
    assert kinds.count("Circle") == 1 and kinds.count("Polygon") == 3  # two blocks and the base
    assert kinds.count("FancyArrowPatch") == 3 and kinds.count("Arc") == 1


def test_fig3_draws_the_loop_of_a_skewed_cycle(tmp_path, monkeypatch):
    """A skewed cycle (issue 13) is drawn as the loop q_a follows, which closes, not as a rectangle."""
    steer = cached_steer(PPR, start=(0.25, 0.79, 1.73), goal=(-0.55, -0.4, 2.35), passive=("q2",))
    (skewed,) = [c for c in steer.cycles if c.skew != 1.0]
    origin = [steer.goal_q[0], steer.goal_q[2]]
    loop = figures.skewed_loop(origin, skewed)
    assert np.allclose(loop[0], loop[-1], atol=1e-12) and np.ptp(loop[:, 0]) > 0 and np.ptp(loop[:, 1]) > 0
    svg = figures.svg(figures.rectangular_path(steer, {"q1": "m", "q2": "m", "q3": "rad"}), "fig3")
    assert "skewed 0.5" in _texts(svg)


def test_figures_drawn_in_workers_are_the_ones_drawn_here(robots, monkeypatch):
    """The report's figures are drawn in forked workers (`figure_set._svgs_and_pdfs`) where there are
    two cores: the same SVG and PDF bytes, in the same order, as drawn one after another here."""
    from eectl.analysis import forked
    from eectl.reporting.figure_set import _svgs_and_pdfs

    cases = _figures_of(robots["prr"])
    drawn = [(name, draw()) for name, (draw, _) in cases.items()]
    monkeypatch.setenv("EECTL_WORKERS", "2")
    monkeypatch.setattr(forked.threading, "active_count", lambda: 1)  # pytest-xdist runs a thread of its own
    monkeypatch.setattr(forked.os, "sched_getaffinity", lambda pid: {0, 1}, raising=False)  # two cores
    assert forked.workers(len(drawn)) == 2
    in_workers = _svgs_and_pdfs(drawn)
    monkeypatch.setenv("EECTL_WORKERS", "1")
    here = _svgs_and_pdfs([(name, draw()) for name, (draw, _) in cases.items()])
    assert len(drawn) > 2 and in_workers == here

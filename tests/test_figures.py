"""eectl.figures: every figure renders from plain data, deterministically, with labelled axes."""

import re
from pathlib import Path

import numpy as np
import pytest

from eectl import figures
from eectl.maps import figure_data
from eectl.pipeline import cached_steer

ROOT = Path(__file__).resolve().parent.parent
PPR = ROOT / "robots" / "ppr.toml"


@pytest.fixture(scope="module")
def ppr(tmp_path_factory):
    """steer.json, trajectory and figure data of the Sect. 6.1 task, and of a plan with a phase 1."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("EECTL_CACHE_DIR", str(tmp_path_factory.mktemp("cache")))
        steer = cached_steer(PPR)
        with_phase1 = cached_steer(PPR, start=(0.3, 0.5, 0.2), start_velocity=(0.0, 0.05, 0.0))
        from eectl.pipeline import cached_analysis

        analysis = cached_analysis(PPR, grid=101, passive=None, symbolic=False)
        data = figure_data(PPR, analysis, steer)
    return {"steer": steer, "phase1": with_phase1, "data": data}


def _texts(svg):
    return " ".join(re.findall(r"<text[^>]*>([^<]*)</text>", svg)) + " " + " ".join(re.findall(r"<!-- (.*?) -->", svg))


def _every_figure(ppr):
    steer, data, units = ppr["steer"], ppr["data"], ppr["data"]["units"]
    columns = steer.trajectory()
    names = steer.coordinates
    t, q = columns["t"], np.column_stack([columns[x] for x in names])
    F = np.column_stack([columns["Fx"], columns["Fy"]])
    s1 = ppr["phase1"]
    c1 = s1.trajectory()
    q1, u1 = np.column_stack([c1[x] for x in names]), np.column_stack([c1["u1"], c1["u2"]])
    maps = data["maps"]["q2"]
    arm = data["arm"]
    return {
        "fig3": (lambda: figures.rectangular_path(steer, units), ["q1 [m]", "q3 [rad]", "A", "B", "C", "D"]),
        "fig4": (lambda: figures.velocity_change_curve(steer, units), ["U2 [rad/s²]", "dq2", "[m/s]", "U2*"]),
        "fig5": (
            lambda: figures.joint_variables(t, q, names, units, (0, 8)),
            ["q1 [m]", "q2 [m]", "q3 [rad]", "time t [s]"],
        ),
        "fig6": (lambda: figures.forces(t, F, (0, 8)), ["Fx", "Fy", "[N]", "time t [s]"]),
        "fig7": (
            lambda: figures.stroboscopic(arm["frames"], np.array(arm["path"]), np.array(arm["corners"])),
            ["x [m]", "y [m]", "A'", "E'"],
        ),
        "fig7-explicit": (
            lambda: figures.stroboscopic([], np.array(arm["path"]), np.array(arm["corners"]), ""),
            ["x (units of the robot file)", "explicit model"],
        ),
        "phase1": (
            lambda: figures.phase1(c1["t"], q1, u1, names, units, s1.active, s1.phase1_time),
            ["Phase 1", "time t [s]", "u1", "q_a"],
        ),
        "whole": (lambda: figures.whole_motion(c1["t"], q1, names, units, s1.phase1_time), ["whole motion", "q2 [m]"]),
        "map26": (
            lambda: figures.condition26_map(maps, 1, 2, units, "(26) q_b = q2"),
            ["q3 [rad]", "holds", "singular"],
        ),
        "detpsi": (lambda: figures.det_psi_map(maps, units, "det Psi q_b = q2"), ["q3 [rad]", "det Ψ"]),
    }


@pytest.mark.parametrize(
    "name", ["fig3", "fig4", "fig5", "fig6", "fig7", "fig7-explicit", "phase1", "whole", "map26", "detpsi"]
)
def test_figure_renders_deterministically_with_labels(ppr, name):
    draw, labels = _every_figure(ppr)[name]
    first, second = draw(), draw()
    assert first.startswith("<?xml") and "<svg" in first
    assert first == second, "the same data must give the same SVG bytes"
    assert "<dc:date>" not in first
    shown = _texts(first)
    for text in labels:
        assert text in shown, f"{text!r} missing from the labels of {name}"


def test_phase1_task_has_a_phase1(ppr):
    assert ppr["phase1"].phase1_time > 0


def test_maps_of_a_two_dimensional_grid(tmp_path, monkeypatch):
    """The PRR's psi depend on (q2, q3): the maps are images over the plane, with the singular set marked."""
    from eectl.pipeline import cached_analysis

    prr = ROOT / "robots" / "prr.toml"
    analysis = cached_analysis(prr, grid=101, passive=None, symbolic=False)
    data = figure_data(prr, analysis, None)
    maps = data["maps"]["q1"]
    assert maps["coordinates"] == ["q2", "q3"] and np.array(maps["singular"]).shape == (101, 101)
    # the fraction where (26) holds is the one analysis.json reports
    stlc = analysis.partition("q1").stlc
    assert np.mean(maps["holds"][f"{stlc.j},{stlc.k}"]) == pytest.approx(stlc.fraction_holds)
    det = np.array(maps["det_psi"], dtype=float)
    svg = figures.det_psi_map({**maps, "det_psi": det}, data["units"], "det Psi")
    assert "<image" in svg and "q2 [rad]" in _texts(svg)
    assert len(svg) < 200_000  # an embedded raster, not 10^4 vector cells
    svg = figures.condition26_map(maps, stlc.j, stlc.k, data["units"], "(26)")
    assert "<image" in svg and "fails" in _texts(svg)


def test_fig3_draws_the_loop_of_a_skewed_cycle(tmp_path, monkeypatch):
    """A skewed cycle (issue 13) is drawn as the loop q_a follows, which closes, not as a rectangle."""
    steer = cached_steer(PPR, start=(0.25, 0.79, 1.73), goal=(-0.55, -0.4, 2.35), passive=("q2",))
    (skewed,) = [c for c in steer.cycles if c.skew != 1.0]
    origin = [steer.goal_q[0], steer.goal_q[2]]
    loop = figures.skewed_loop(origin, skewed)
    assert np.allclose(loop[0], loop[-1], atol=1e-12) and np.ptp(loop[:, 0]) > 0 and np.ptp(loop[:, 1]) > 0
    svg = figures.rectangular_path(steer, {"q1": "m", "q2": "m", "q3": "rad"})
    assert "skewed 0.5" in _texts(svg)

"""eectl.robustness and eectl.sweep: the typed studies, the same as the command line's JSON,
their options refused before anything is computed, os.environ left as found."""

import json
import os
from pathlib import Path

import pytest
from click.testing import CliRunner

import eectl
from eectl.cli import main
from eectl.errors import OptionError
from eectl.store.files import dumps_json
from eectl.store.study_results import RobustnessResult, SweepResult
from eectl.studies import cached

PPR = Path(__file__).resolve().parents[1] / "robots" / "ppr.toml"


def _cli(args, out: Path) -> bytes:
    result = CliRunner().invoke(main, [*args, "--no-cache", "--out", str(out)])
    assert result.exit_code == 0, result.output
    return next(out.glob("*.json")).read_bytes()


def test_robustness_is_the_command_lines_document(tmp_path):
    before = dict(os.environ)
    r = eectl.robustness(PPR, perturb=0.05, trials=2, replan=True, seed=3, scheduler="inprocess", cache=False)
    assert dict(os.environ) == before
    assert isinstance(r, RobustnessResult)
    assert (r.trials, r.perturb, r.seed, len(r.results), r.passive) == (2, 0.05, 3, 2, ("q2",))  # as asked; Sect. 6.1
    assert r.replanned is not None and r.max_cycles == 20  # the default of --max-cycles
    args = ["robustness", str(PPR), "--perturb", "0.05", "--trials", "2", "--replan", "--seed", "3"]
    written = _cli([*args, "--scheduler", "inprocess"], tmp_path / "out")
    assert dumps_json(r.to_document()).encode() == written
    assert RobustnessResult.from_document(json.loads(written)) == r


def test_sweep_is_the_command_lines_document(tmp_path):
    before = dict(os.environ)
    s = eectl.sweep(PPR, [("q3.mass", 0.5, 2, 3)], scheduler="inprocess", cache=False)
    assert dict(os.environ) == before
    assert isinstance(s, SweepResult)
    assert s.names == ("q3.mass",) and [p.values for p in s.points] == [(0.5,), (1.25,), (2.0,)]  # linspace
    assert [len(p.partitions) for p in s.points] == [3, 3, 3]  # q_b = q1, q2 or q3
    written = _cli(["sweep", str(PPR), "--param", "q3.mass=0.5:2:3", "--scheduler", "inprocess"], tmp_path / "out")
    assert dumps_json(s.to_document()).encode() == written
    assert eectl.sweep(PPR, ["q3.mass=0.5:2:3"], scheduler="inprocess") == SweepResult.from_document(
        json.loads(written)
    )


def _not_computed(*args, **kwargs):
    raise AssertionError("computed")


ROBUSTNESS_BAD = {
    "perturb": {"perturb": 0.7},
    "perturb, not a number": {"perturb": float("nan")},
    "trials": {"trials": 0},
    "trials, a float": {"trials": 2.5},
    "replan": {"replan": "yes"},
    "seed": {"seed": -1},
    "tolerance": {"tolerance": 0.0},
    "max_cycles": {"max_cycles": 3},  # without replan
    "scheduler": {"scheduler": 8786},
    "workers": {"workers": 0},
    "cache": {"cache": "no"},
}


@pytest.mark.parametrize("bad", list(ROBUSTNESS_BAD.values()), ids=list(ROBUSTNESS_BAD))
def test_robustness_refuses_a_bad_option_before_computing(bad, monkeypatch, tmp_path):
    monkeypatch.setattr(cached, "cached_robustness", _not_computed)
    before = dict(os.environ)
    given = {"perturb": 0.05, "trials": 2, "scheduler": "inprocess", **bad}
    with pytest.raises(OptionError) as error:
        eectl.robustness(PPR, **given)
    assert error.value.option == next(iter(bad))
    assert dict(os.environ) == before
    assert not (tmp_path / "cache").exists()


SWEEP_BAD = {
    "a string, not a list": ({"params": "q3.mass=0.5:2:3"}, "param"),
    "none": ({"params": []}, "param"),
    "lo above hi": ({"params": [("q3.mass", 2, 0.5, 3)]}, "param"),
    "bad text": ({"params": ["q3.mass=0.5:2"]}, "param"),
    "swept twice": ({"params": ["q3.mass=0.5:2:3", ("q3.mass", 1, 2, 2)]}, "param"),
    "exact": ({"exact": 1}, "exact"),
    "scheduler": ({"scheduler": ["tcp://host:8786"]}, "scheduler"),
    "workers": ({"workers": -2}, "workers"),
    "cache": ({"cache": None}, "cache"),
}


@pytest.mark.parametrize("bad, option", list(SWEEP_BAD.values()), ids=list(SWEEP_BAD))
def test_sweep_refuses_a_bad_option_before_computing(bad, option, monkeypatch, tmp_path):
    monkeypatch.setattr(cached, "cached_sweep", _not_computed)
    given = {"params": [("q3.mass", 0.5, 2, 3)], "scheduler": "inprocess", **bad}
    with pytest.raises(OptionError) as error:
        eectl.sweep(PPR, given.pop("params"), **given)
    assert error.value.option == option
    assert not (tmp_path / "cache").exists()


def test_the_studies_are_in_the_api():
    assert {"robustness", "sweep"} <= set(eectl.__all__)

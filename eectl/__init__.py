"""eectl: redundant robots under end-effector commands (De Luca, Mattone, Oriolo).

The command line's steps and studies as functions, for scripts and notebooks.  Each returns an
immutable result of `eectl.store.results` and shares the cache with ``eectl analyze|steer|report``.

Examples
--------
>>> import eectl
>>> a = eectl.analyze("robots/ppr.toml", grid=21)
>>> a.partition("q2").form
'caplygin'
>>> a.partition("q2").stlc.verdict
'holds'
>>> a.partition("q2").singular_set
'cos(q3) = 0'
"""

import contextlib
import os
from collections.abc import Iterable

from eectl import options
from eectl.defaults import GRID
from eectl.errors import OptionError, RobotFileError
from eectl.version import __version__ as __version__  # re-exported: eectl.__version__

__all__ = ["load_robot", "analyze", "steer", "report", "robustness", "sweep"]


def load_robot(path):
    """Read and validate a robot file (the format of ``robot-format.md``).

    Parameters
    ----------
    path : str or os.PathLike
        A robot file: TOML, or URDF (a planar serial chain; see the manual's robot-file page).

    Returns
    -------
    eectl.model.robot.Robot
        Its coordinates, links or explicit model, parameters and ``[steer]`` defaults.

    Raises
    ------
    eectl.errors.RobotFileError
        The file breaks the format; the message names the file and the key (the CLI's exit 2).

    Examples
    --------
    >>> r = eectl.load_robot("robots/prr.toml")
    >>> r.coordinates, r.n, r.m
    (('q1', 'q2', 'q3'), 3, 2)
    """
    # imported when called: every import of an eectl module runs this file first
    from eectl.model.robot import load_robot as load

    with _as_found():
        return load(_robot_file(path))


def analyze(
    path, *, grid: int = GRID, passive=None, symbolic: bool = False, conditions: bool = False, cache: bool = True
):
    """`eectl analyze` as a function: dynamics, feedback (7), forms, STLC and Brockett.

    Parameters
    ----------
    path : str or os.PathLike
        A robot file.
    grid : int, default 101
        Grid points per coordinate for the fractions and maps of the controllability tests
        (the verdicts do not depend on it).
    passive : str or sequence of str, optional
        The passive coordinates q_b (``"q2"`` or ``["q2"]``); default: every choice.
    symbolic : bool, default False
        Keep the ``[parameters]`` as symbols in the printed expressions.
    conditions : bool, default False
        Also the parameter values where each decision changes (``parameter_conditions`` of each
        partition, `eectl.store.results.ParameterCondition`); the analysis is otherwise unchanged.
    cache : bool, default True
        Read and fill the cache shared with the command line.

    Returns
    -------
    eectl.store.results.Analysis

    Raises
    ------
    eectl.errors.BadInputError
        A bad robot file or option (the CLI's exit 2).
    eectl.errors.ComputationError
        A failed computation (the CLI's exit 1).

    Examples
    --------
    >>> prr = eectl.analyze("robots/prr.toml", grid=21, passive="q1")
    >>> p = prr.partition("q1")
    >>> p.form, p.stlc.verdict, p.stlc_input_change.verdict
    ('triangular', 'inconclusive', 'holds on part')
    """
    # imported when called: every import of an eectl module runs this file first
    from eectl.pipeline import cached_analysis

    path, grid = _robot_file(path), options.bounded("grid", grid)
    passive = None if passive is None else options.names("passive", passive)
    symbolic, cache = options.switch("symbolic", symbolic), options.switch("cache", cache)
    conditions = options.switch("conditions", conditions)
    with _as_found():
        return cached_analysis(
            path, grid=grid, passive=passive, symbolic=symbolic, conditions=conditions, use_cache=cache
        )


def steer(
    path,
    *,
    goal=None,
    start=None,
    start_velocity=None,
    passive=None,
    cycle_time=None,
    max_accel=None,
    phase1_gain=None,
    dt=None,
    fastest: bool = False,
    plant=None,
    noise=None,
    seed=None,
    hold: bool = False,
    replan: bool = False,
    tolerance=None,
    max_cycles=None,
    cache: bool = True,
):
    """`eectl steer` as a function: plan the two-phase reconfiguration (Sect. 5) and verify it on
    the full model (3).  Options left out come from the file's ``[steer]`` table.

    Parameters
    ----------
    path : str or os.PathLike
        A robot file.
    goal, start, start_velocity : sequence of float, optional
        q at the goal (reached at rest), q and q' at the start, in the order of the coordinates.
    passive : str or sequence of str, optional
        The passive coordinates q_b; default: chosen (preferred form, then distance from (5)).
    cycle_time : float, optional
        T2 = 4 delta of one rectangular cycle (default 8 s).
    max_accel, phase1_gain : sequence of float, optional
        Bounds on the cycle amplitudes |U_i| and on |u_i| in phase 1.
    dt : float, optional
        Sampling step of the trajectory (default 0.01 s).
    fastest : bool, default False
        Use the shortest cycle time for which the task is feasible.
    plant : str or os.PathLike, optional
        A second robot file with the same coordinates: the verified plan is then run on it, F of (7)
        computed with the model's dynamics (``SteerResult.execution``; the trajectory is that run).
    noise : float, optional
        Standard deviation of the noise on each measured q_i and q_i' (seeded by ``seed``, default 0).
    hold : bool, default False
        A sampled controller: F computed every ``dt`` and held (implied by ``noise``).
    replan, tolerance, max_cycles : optional
        Re-plan from the measured state after phase 1 and each cycle, until every |q_i - q_d,i| and
        |q_i'| is at most ``tolerance`` (default 1e-4) or ``max_cycles`` cycles (default 20) have run:
        ``execution.replan`` then says whether it was reached (no exception when it was not).
    cache : bool, default True
        Read and fill the cache shared with the command line.

    Returns
    -------
    eectl.store.results.SteerResult
        The plan, its verification, and the trajectory (``.trajectory()`` as arrays).

    Raises
    ------
    eectl.errors.OptionError
        A bad option, named (``goal``, ``cycle_time``, ...).
    eectl.errors.ComputationError
        No plan (``UnreachableGoalError``, ``SingularConfigurationError``), or one that misses.

    Examples
    --------
    >>> s = eectl.steer("robots/ppr.toml")            # Sect. 6.1, from the file's [steer] table
    >>> s.passive, len(s.cycles), round(s.cycles[0].U[1], 4)
    (('q2',), 1, -0.6589)
    >>> s.final_error < 1e-9
    True
    """
    # imported when called: every import of an eectl module runs this file first
    from eectl.pipeline import cached_steer

    vectors = {"goal": goal, "start": start, "start_velocity": start_velocity}
    vectors.update(max_accel=max_accel, phase1_gain=phase1_gain)
    given = {name: None if value is None else options.reals(name, value) for name, value in vectors.items()}
    given.update({name: options.switch(name, value) for name, value in [("fastest", fastest), ("hold", hold)]})
    given.update(
        cycle_time=None if cycle_time is None else options.bounded("cycle_time", cycle_time),
        dt=None if dt is None else options.bounded("dt", dt),
        passive=None if passive is None else options.names("passive", passive),
        plant=None if plant is None else options.path("plant", plant),
        **options.execution(
            {"noise": noise, "seed": seed, "replan": replan, "tolerance": tolerance, "max_cycles": max_cycles}
        ),
    )
    path, cache = _robot_file(path), options.switch("cache", cache)
    with _as_found():
        return cached_steer(path, use_cache=cache, **given)


def report(
    path,
    *,
    out=None,
    cache: bool = True,
    plant=None,
    replan=False,
    robustness=None,
    trials=20,
    sweep=(),
    sweep_exact=False,
    conditions=False,
):
    """`eectl report` as a function: the HTML and PDF report of a robot file.

    Parameters
    ----------
    path : str or os.PathLike
        A robot file.
    out : str or os.PathLike, optional
        A folder to write the files into (together, atomically); default: nothing is written.
        A folder or a file in it that cannot be written is refused (``OptionError`` on ``out``)
        before anything is computed.
    cache : bool, default True
        Read and fill the cache shared with the command line.
    plant, replan, robustness, trials, sweep, sweep_exact : optional
        The studies of the report's Sect. 5, as the options of `eectl report`: a plant file (run
        re-planned with ``replan``), P of a Monte Carlo over ``trials`` plants, and swept
        parameters as ``"NAME=LO:HI:N"`` strings (each point analysed exactly with ``sweep_exact``).
    conditions : bool, default False
        Add the section "What changes the structure" (the parameter conditions of a file with
        ``[parameters]``, as ``analyze(..., conditions=True)``, with maps), as ``--conditions``.

    Returns
    -------
    eectl.reporting.render.Report
        ``files`` (name -> bytes: report.html, report.pdf, analysis.json, steer.json,
        trajectory.csv, each figure as SVG and PDF, figures.md), ``plan_error`` (why there is
        no plan, or None) and ``pdf_skipped`` (why report.pdf is missing: WeasyPrint cannot load
        pango; or None).
    """
    # imported when called: every import of an eectl module runs this file first
    from eectl.reporting.render import REPORT_FILES, Studies, build_report, write_report

    path, cache = _robot_file(path), options.switch("cache", cache)
    out = None if out is None else options.path("out", out)
    plant = None if plant is None else options.path("plant", plant)
    perturb = None if robustness is None else options.bounded("perturb", robustness, "robustness")
    try:  # named as this function's keyword
        swept = _swept(sweep)
    except OptionError as error:
        raise OptionError("sweep", error.problem) from None
    switches = [options.switch(name, x) for name, x in [("replan", replan), ("sweep_exact", sweep_exact)]]
    trials = options.bounded("trials", trials)
    studies = Studies(plant, switches[0], perturb, trials, swept, switches[1], options.switch("conditions", conditions))
    if plant is not None:  # read and checked before anything is computed
        # imported when called: every import of an eectl module runs this file first
        from eectl.model.robot import load_robot
        from eectl.steering.plant import load_plant

        load_plant(plant, load_robot(path))
    if out is not None:
        REPORT_FILES.check(out)
    with _as_found():
        result = build_report(path, use_cache=cache, studies=studies)
        if out is not None:
            write_report(out, result)
    return result


def robustness(
    path,
    *,
    perturb,
    trials=100,
    replan=False,
    seed=0,
    tolerance=None,
    max_cycles=None,
    scheduler=None,
    workers=2,
    cache=True,
):
    """`eectl robustness` as a function: the file's ``[steer]`` plan run on ``trials`` plants whose
    link masses, inertias and lengths are each off by a factor uniform in [1 - perturb, 1 + perturb].

    Parameters
    ----------
    path : str or os.PathLike
        A robot file with a ``[[joints]]`` chain and a ``[steer]`` goal.
    perturb : float
        P, the largest relative error of a link parameter (0 <= P < 0.5).
    trials : int, default 100
        The plants drawn; trial i is seeded by (``seed``, i), whatever the workers.
    replan : bool, default False
        Also run each plant re-planned from the measured state after phase 1 and each cycle.
    seed : int, default 0
        The seed of the factors.
    tolerance, max_cycles : optional
        Within the tolerance: every |q_i - q_d,i| and |q_i'| at most ``tolerance`` (default 1e-4);
        re-planning stops after ``max_cycles`` cycles (default 20; needs ``replan``).
    scheduler : str, optional
        A Dask scheduler's address (``tcp://host:8786``), or ``"inprocess"`` to run the trials in
        this process; default: ``workers`` local worker processes.
    workers : int, default 2
        Local worker processes (without ``scheduler``).
    cache : bool, default True
        Read and fill the cache shared with the command line (keyed without ``scheduler`` and
        ``workers``: the results do not depend on them).

    Returns
    -------
    eectl.store.results.RobustnessResult
        The distributions of the final errors (``open_loop``, ``replanned``) and every trial
        (``results``); ``to_document()`` is robustness.json.

    Raises
    ------
    eectl.errors.OptionError
        A bad option, named (``perturb``, ``trials``, ``scheduler``, ...), before anything is computed.
    eectl.errors.BadInputError
        A bad robot file, one without a chain or a ``[steer]`` goal.
    eectl.errors.ComputationError
        No nominal plan.

    Examples
    --------
    >>> r = eectl.robustness("robots/ppr.toml", perturb=0.05, trials=2, scheduler="inprocess")  # doctest: +SKIP
    >>> r.trials, len(r.results), r.open_loop.failed  # doctest: +SKIP
    (2, 2, 0)
    """
    # imported when called: every import of an eectl module runs this file first
    from eectl.studies.cached import cached_robustness

    path, cache = _robot_file(path), options.switch("cache", cache)
    given = options.robustness(
        perturb=perturb,
        trials=trials,
        replan=replan,
        seed=seed,
        tolerance=tolerance,
        max_cycles=max_cycles,
        scheduler=scheduler,
        workers=workers,
    )
    with _as_found():
        return cached_robustness(path, use_cache=cache, **given)


def sweep(path, params, *, exact=False, scheduler=None, workers=2, cache=True):
    """`eectl sweep` as a function: for every point of a grid of ``[parameters]`` values, the form
    of each choice of q_b and the shares of a configuration grid where condition (26) holds and
    where Psi is indefinite, numerically from one derivation.

    Parameters
    ----------
    path : str or os.PathLike
        A robot file.
    params : sequence of str or of (str, float, float, int)
        One or two swept names with their values, ``"NAME=LO:HI:N"`` as ``eectl sweep --param``
        or ``(name, lo, hi, N)``: N values from LO to HI; a name is a ``[parameters]`` entry or a
        link value ``JOINT.FIELD`` (``"q3.mass"``).
    exact : bool, default False
        Also analyse every point as `analyze` does (exact forms and verdicts; one analysis a point).
    scheduler : str, optional
        A Dask scheduler's address, or ``"inprocess"``; default: ``workers`` local worker processes.
    workers : int, default 2
        Local worker processes (without ``scheduler``).
    cache : bool, default True
        Read and fill the cache shared with the command line.

    Returns
    -------
    eectl.store.results.SweepResult
        Every choice of q_b at every point (``points``); ``to_document()`` is sweep.json.

    Raises
    ------
    eectl.errors.OptionError
        Bad ``params`` (named ``param``, as ``--param``) or another bad option, before anything is computed.
    eectl.errors.BadInputError
        A bad robot file, or a swept name it does not have.

    Examples
    --------
    >>> s = eectl.sweep("robots/ppr.toml", ["q3.mass=0.5:2:3"], scheduler="inprocess")  # doctest: +SKIP
    >>> s.names, [p.values for p in s.points]  # doctest: +SKIP
    (('q3.mass',), [(0.5,), (1.25,), (2.0,)])
    """
    # imported when called: every import of an eectl module runs this file first
    from eectl.studies.cached import cached_sweep

    path, cache = _robot_file(path), options.switch("cache", cache)
    swept = _swept(params)
    if not swept:
        raise OptionError("param", "give at least one NAME=LO:HI:N")
    on = {
        "exact": options.switch("exact", exact),
        "scheduler": None if scheduler is None else options.address("scheduler", scheduler),
        "workers": options.bounded("workers", workers),
    }
    with _as_found():
        return cached_sweep(path, swept, use_cache=cache, **on)


def _swept(params):
    """``params`` as checked (name, lo, hi, N) tuples, from ``"NAME=LO:HI:N"`` strings or the tuples."""
    # imported when called: every import of an eectl module runs this file first
    from eectl.studies.sweep import check, parse

    if isinstance(params, str) or not isinstance(params, Iterable):
        raise OptionError(
            "param", f"expected NAME=LO:HI:N strings or (name, lo, hi, N) tuples, got {options.shown(params)}"
        )
    return check(tuple(parse(x) if isinstance(x, str) else x for x in params))


def _robot_file(path):
    """``path`` as a robot file's name, else bad input naming it (nothing is opened)."""
    try:
        return options.path("path", path)
    except OptionError as error:
        raise RobotFileError(options.shown(path), "", error.problem) from None


@contextlib.contextmanager
def _as_found():
    """Run the body and leave ``os.environ`` as it was (the PDF engine and Dask's workers set variables)."""
    before = dict(os.environ)
    try:
        yield
    finally:
        for name in set(os.environ) - set(before):
            del os.environ[name]
        for name, value in before.items():
            if os.environ.get(name) != value:
                os.environ[name] = value

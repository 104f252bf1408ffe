"""The command line: a thin shell over the library (``eectl analyze|steer|report|export-urdf``).

Every failure is one line on stderr, ``eectl: error: ...``, with exit status
2 (bad input or usage) or 1 (a computation that failed), never a traceback;
``EECTL_DEBUG=1`` shows the traceback of an internal error.
"""

from __future__ import annotations

import contextlib
import functools
import gc
import os
import re
import shutil
import sys
import tomllib
import warnings
from pathlib import Path

import click
from click.core import ParameterSource

from eectl import options, pipeline
from eectl.defaults import GRID
from eectl.errors import BadInputError, EectlError, ModelNote, OptionError, flag
from eectl.limits import DEFAULT_TIME_LIMIT, deadline
from eectl.store.files import Outputs, dumps_json, read_robot_bytes
from eectl.studies import cached  # the cached steps are called through their modules (monkeypatch targets)
from eectl.version import __version__


def _progress():
    """Progress on stderr (`eectl.reporting.terminal.Progress`): a bar on a terminal, plain lines elsewhere."""
    # rich: when a command runs, not for --help or --version
    from eectl.reporting.terminal import Progress

    return Progress(live=sys.stderr.isatty())


def _summary(summary, result) -> str:
    """A table of `eectl.reporting.terminal` for stdout: the terminal's width and styles there, else plain text."""
    if sys.stdout.isatty():
        return summary(result, width=shutil.get_terminal_size().columns, color=True)
    return summary(result)


def _one_line(message) -> str:
    """A message as one inert line: its breaks joined, its control characters escaped
    (a message may quote a file's key or a path)."""
    # rich: when a command runs, not for --help or --version
    from eectl.reporting.terminal import printable

    return printable(" ".join(str(message).split()))


def _fail(message: str, code: int):
    click.echo("eectl: error: " + _one_line(message), err=True)
    sys.exit(code)


class _Eectl(click.Group):
    """The group, with one-line errors for usage mistakes and for anything that escapes a command."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        debug = bool(os.environ.get("EECTL_DEBUG"))
        if not debug:
            # NaN and overflow are handled where they arise; numpy's warnings would break the one-line promise
            warnings.simplefilter("ignore", RuntimeWarning)
        notes = {}  # what a model leaves out (ModelNote): said once, unless the input is refused
        try:
            with _noted(notes):
                code = super().main(args, "eectl", complete_var, standalone_mode=False, **extra)
        except click.UsageError as error:
            hint = f" (see '{error.ctx.command_path} --help')" if error.ctx else ""
            _fail(error.format_message() + hint, 2)
        except click.ClickException as error:
            _fail(error.format_message(), error.exit_code)
        except click.Abort:
            _fail("interrupted", 130)
        except EectlError as error:
            if not isinstance(error, BadInputError):
                _say(notes)
            _fail(error.render(flag), error.exit_code)
        except MemoryError:
            _fail("out of memory; try a smaller --grid, a larger --dt or fewer joints", 1)
        except Exception as error:
            if debug:
                raise
            if type(error).__name__ == "LinAlgError":  # numpy's, met where B(q) or det (5) is singular
                _fail(
                    f"a singular matrix was met ({error}): B(q) or the feedback (7) is singular at a "
                    "configuration the checks did not sample",
                    1,
                )
            _fail(f"internal error ({type(error).__name__}: {error}); EECTL_DEBUG=1 shows the traceback", 1)
        _say(notes)
        sys.exit(code or 0)


@contextlib.contextmanager
def _noted(notes: dict):
    """Collect the ModelNote warnings into ``notes`` (message -> None), other warnings shown as before."""
    with warnings.catch_warnings():
        shown = warnings.showwarning
        warnings.simplefilter("always", ModelNote)

        def show(message, category, *where, **options):
            if issubclass(category, ModelNote):
                notes[str(message)] = None
            else:
                shown(message, category, *where, **options)

        warnings.showwarning = show
        yield


def _say(notes: dict) -> None:
    for note in notes:
        click.echo("eectl: " + _one_line(note), err=True)


def run() -> None:
    """The ``eectl`` console script and ``python -m eectl``: `main` with fewer garbage collections.

    The derivation allocates millions of short-lived sympy and FLINT objects, which reference
    counting frees; the collector's default young-generation threshold (700 allocations) makes it
    walk them over and over (a 3-joint chain's analysis: 1.58 to 1.50 s, median of 7 alternated
    runs). At exit the objects are frozen (`gc.freeze`): the interpreter's last collections would
    walk every object the derivation made, 0.4 s of a 3-joint chain's 3.5 s; the outputs are
    written and flushed before."""
    gc.set_threshold(GC_YOUNG_THRESHOLD, 20, 100)
    try:
        main()
    finally:
        gc.freeze()


#: Allocations between collections of the youngest generation (Python's default: 700).
GC_YOUNG_THRESHOLD = 50_000


class _Checked(click.ParamType):
    """A value checked by a function of `eectl.options`, the one the Python API checks it with;
    refused as click refuses a value (one line, exit 2), before the command runs."""

    def __init__(self, name, check):
        self.name, self._check = name, check

    def convert(self, value, param, ctx):
        try:
            return self._check(param.name if param else self.name, value)
        except OptionError as error:
            self.fail(error.problem, param, ctx)


def _bounded(kind, name="number"):
    """An option of `eectl.options.INTEGERS` or `REALS` (their ranges)."""
    return _Checked(name, lambda option, value: options.bounded(kind, value))


_ADDRESS = _Checked("address", options.address)


def _names(ctx, param, value):
    return None if value is None else _checked(options.names, param, value)


def _numbers(ctx, param, value):
    """Comma-separated finite numbers of at most 1e6 in size."""
    return None if value is None else _checked(options.reals_text, param, value)


def _folder(ctx, param, value):
    if value is None:
        return None
    if not value.strip():
        raise click.BadParameter("an empty folder name (use --out . for the current folder)")
    return Path(value)  # whether the system takes the name: `eectl.store.files.unwritable`


def _file(ctx, param, value):
    """A file's name that the system can take."""
    return None if value is None else _checked(options.path, param, value)


def _checked(check, param, value):
    try:
        return check(param.name, value)
    except OptionError as error:
        raise click.BadParameter(error.problem) from None


def _refuse_if_typed(option, problem):
    """Refuse ``option`` when it was typed (not its default): it would be ignored, as ``problem`` says."""
    if click.get_current_context().get_parameter_source(option) is ParameterSource.COMMANDLINE:
        raise OptionError(option, problem)


def common_options(command):
    """--out, --no-cache and --time-limit, shared by every command."""
    options = [
        click.option("--out", callback=_folder, metavar="DIR", help="Output folder (default reports/<name>/)."),
        click.option("--no-cache", is_flag=True, help="Recompute everything (and refresh the cache)."),
        click.option(
            "--time-limit",
            type=_bounded("time_limit"),
            default=DEFAULT_TIME_LIMIT,
            show_default=True,
            help="Seconds a robot's computation may take before it is stopped (exit 1; at most 1e6).",
        ),
    ]
    return functools.reduce(lambda c, option: option(c), reversed(options), command)


def dask_options(work: str):
    """--scheduler and --workers, shared by the commands whose ``work`` runs on Dask."""

    def decorate(command):
        command = click.option(
            "--workers",
            type=_bounded("workers", "integer"),
            default=2,
            show_default=True,
            help="Local worker processes.",
        )(command)
        return click.option(
            "--scheduler",
            type=_ADDRESS,
            metavar="ADDRESS",
            help=f"A Dask scheduler to run the {work} on (default: local workers).",
        )(command)

    return decorate


#: Help as wide as the terminal, up to 100 columns (click's default stops at 80).
HELP_WIDTH = 100


@click.group(cls=_Eectl, context_settings={"max_content_width": HELP_WIDTH})
@click.version_option(__version__, prog_name="eectl")
def main():
    """Analysis and steering of redundant robots driven by end-effector forces.

    The commands share cached results: report reuses what analyze and steer derived for the
    same file. Results go to stdout, progress to stderr; see 'eectl COMMAND --help'.
    """


@main.command(short_help="Dynamics, linearization, forms, STLC and Brockett of a robot.")
@click.argument("robot_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--passive",
    callback=_names,
    metavar="NAMES",
    help="Passive coordinates q_b, comma-separated (default: every choice).",
)
@click.option(
    "--grid",
    type=_bounded("grid", "integer"),
    default=GRID,
    show_default=True,
    help="Grid points per coordinate for the controllability test.",
)
@click.option("--symbolic", is_flag=True, help="Keep the [parameters] as symbols in the printed expressions.")
@click.option(
    "--conditions",
    is_flag=True,
    help="Also the parameter values where each structural decision changes, and list them all.",
)
@common_options
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON instead of a table.")
def analyze(robot_file, passive, grid, symbolic, conditions, out, no_cache, time_limit, as_json):
    """Dynamics, partial feedback linearization, forms, STLC and Brockett for ROBOT_FILE.

    For every choice of passive coordinates q_b (or the one of --passive): the rank condition
    (5), the linearization (7)-(9), the form of Sect. 3, condition (26) of Prop. 3 over a grid
    of configurations (and after an input change u = T v), and Brockett's condition, Prop. 4.
    Prints a table of the choices and the detail of each; writes DIR/analysis.json.

    \b
    Examples:
      eectl analyze robots/ppr.toml
      eectl analyze robots/prr.toml --passive q1 --grid 401 --out /tmp/prr
    """
    # rich: when a command runs, not for --help or --version
    from eectl.reporting.terminal import analysis_summary

    outputs = Outputs(ANALYZE_FILES)
    folder = _checked_folder(out, robot_file, outputs)
    with _progress() as progress, deadline(time_limit, lambda: progress.step):
        result = pipeline.cached_analysis(
            robot_file,
            grid=grid,
            passive=passive,
            symbolic=symbolic,
            conditions=conditions,
            use_cache=not no_cache,
            progress=progress,
        )
    text = dumps_json(result.to_document())
    outputs.write(folder, {"analysis.json": text})
    click.echo(text.rstrip("\n") if as_json else _summary(analysis_summary, result))


@main.command(short_help="Steer to a goal in two phases, verified on the full model.")
@click.argument("robot_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--start", callback=_numbers, metavar="Q", help="q at the start, comma-separated (default [steer].start or zeros)."
)
@click.option(
    "--start-velocity",
    callback=_numbers,
    metavar="QD",
    help="q' at the start (default [steer].start_velocity or zeros).",
)
@click.option(
    "--goal", callback=_numbers, metavar="Q", help="q at the goal, reached with q' = 0 (default [steer].goal)."
)
@click.option(
    "--passive",
    callback=_names,
    metavar="NAMES",
    help="Passive coordinates q_b (default [steer].passive, else chosen).",
)
@click.option(
    "--cycle-time", type=_bounded("cycle_time"), help="Duration T2 = 4 delta of one rectangular cycle (default 8 s)."
)
@click.option(
    "--max-accel", callback=_numbers, metavar="U", help="Bounds on the cycle amplitudes |U_i| (default 1 each)."
)
@click.option(
    "--phase1-gain",
    callback=_numbers,
    metavar="GAMMA",
    help="Bounds gamma_i on |u_i| in phase 1 (default --max-accel).",
)
@click.option("--dt", type=_bounded("dt"), help="Sampling step of trajectory.csv (default 0.01 s).")
@click.option("--fastest", is_flag=True, help="Use the shortest cycle time for which the task is feasible.")
@click.option(
    "--plant",
    type=click.Path(dir_okay=False),
    callback=_file,
    help="Run the verified plan on this robot file (same coordinates, other parameters).",
)
@click.option(
    "--noise", type=_bounded("noise"), help="Std. deviation of the noise on each measured q_i, q_i' (implies --hold)."
)
@click.option("--seed", type=_bounded("seed", "integer"), help="Seed of the measurement noise (default 0).")
@click.option("--hold", is_flag=True, help="Sampled controller: F computed every --dt and held.")
@click.option("--replan", is_flag=True, help="Measure after phase 1 and each cycle, and plan the rest from there.")
@click.option(
    "--tolerance", type=_bounded("tolerance"), help="Re-planning stops within this of q_d and rest (default 1e-4)."
)
@click.option(
    "--max-cycles",
    type=_bounded("max_cycles", "integer"),
    help="Re-planning stops after this many cycles (default 20; exit 1).",
)
@common_options
@click.option("--json", "as_json", is_flag=True, help="Print steer.json, with the timing, instead of the table.")
def steer(robot_file, out, no_cache, time_limit, as_json, **given):
    """Plan the two-phase reconfiguration of Sect. 5-6 and verify it on the full model.

    Phase 1 brings the active coordinates q_a to the goal in the shortest time; phase 2
    moves the passive q_b with rectangular cycles in q_a. The plan is simulated on the full
    model (3). Prints a table of the phases and cycles; writes DIR/steer.json and
    DIR/trajectory.csv. The defaults come from the file's [steer] table.

    \b
    Examples:
      eectl steer robots/ppr.toml
      eectl steer robots/ppr.toml --start 0.3,-0.2,0.4 --goal 0,0,0 --out /tmp/ppr
    """
    # rich: when a command runs, not for --help or --version
    from eectl.reporting.terminal import steer_summary

    outputs = Outputs(STEER_FILES + (REPLAN_FILES if given["replan"] else ()))
    folder = _checked_folder(out, robot_file, outputs)
    with _progress() as progress, deadline(time_limit, lambda: progress.step):
        result = pipeline.cached_steer(robot_file, use_cache=not no_cache, progress=progress, **given)
    doc = result.to_document()
    # trajectory.csv first: steer.json, which describes it, lands last
    replan = result.execution.replan if result.execution else None
    outputs.write(
        folder,
        {
            "trajectory.csv": result.trajectory_csv,
            **(_figure("replan", result) if replan else {}),
            "steer.json": dumps_json(doc),
        },
    )
    # --json: steer.json with the seconds spent (not in the file, so that it is reproducible byte for byte)
    click.echo(
        dumps_json({**doc, "timing": dict(result.timing)}).rstrip("\n") if as_json else _summary(steer_summary, result)
    )
    if replan and not replan.reached:  # the files are the result of the run: written, then exit 1
        _fail(
            f"re-planning stopped before the tolerance {replan.tolerance:g}: {replan.stopped}; "
            f"final error {result.execution.final_error:.3g}",
            1,
        )


#: The options of `eectl robustness` / `eectl sweep` by the names `eectl report` gives them.
_REPORT_OPTIONS = {"perturb": "robustness", "param": "sweep"}


@contextlib.contextmanager
def _named_as_report_options():
    """An `OptionError` about a study's option, re-raised with the name `eectl report` gives it."""
    try:
        yield
    except OptionError as error:
        if error.option not in _REPORT_OPTIONS:
            raise
        raise OptionError(_REPORT_OPTIONS[error.option], error.problem) from None


def _sweep_params(ctx, param, values):
    with _named_as_report_options():
        return _params(ctx, param, values) if values else ()


@main.command(short_help="HTML and PDF report of one robot or of a folder's robots.")
@click.argument("robot", type=click.Path(path_type=Path))
@click.option("--all", "every", is_flag=True, help="ROBOT is a folder: report every *.toml in it.")
@click.option(
    "--plant",
    type=click.Path(dir_okay=False),
    callback=_file,
    help="Sect. 5: run the plan on this robot file (same coordinates), as steer --plant.",
)
@click.option("--replan", is_flag=True, help="Sect. 5: re-plan on the plant after phase 1 and each cycle.")
@click.option(
    "--robustness",
    "perturb",
    type=_bounded("perturb"),
    metavar="P",
    help="Sect. 5: Monte Carlo over parameter errors of P.",
)
@click.option(
    "--trials", type=_bounded("trials", "integer"), default=20, show_default=True, help="Plants drawn for --robustness."
)
@click.option(
    "--sweep",
    "params",
    multiple=True,
    callback=_sweep_params,
    metavar="NAME=LO:HI:N",
    help="Sect. 5: sweep a [parameters] entry or link value, as eectl sweep --param (repeat for a grid).",
)
@click.option("--sweep-exact", is_flag=True, help="Analyse every point of --sweep exactly, as sweep --exact.")
@click.option(
    "--conditions",
    is_flag=True,
    help="Add the section 'What changes the structure': the parameter conditions, as analyze --conditions, with maps.",
)
@common_options
def report(robot, every, plant, replan, perturb, trials, params, sweep_exact, conditions, out, no_cache, time_limit):
    """HTML and PDF report (Figs. 3-7, tables, reproduction of the paper) for ROBOT, or every robot in a folder.

    With --all, --out is the parent of the <name>/ folders (default reports/); a
    robot that fails is reported on its own line and the others are written.
    --plant, --robustness and --sweep add a Sect. 5 beyond the paper, with the
    results of steer --plant, robustness --replan and sweep (shared through the cache).

    \b
    Examples:
      eectl report robots/ppr.toml
      eectl report --all robots/
      eectl report robots/ppr.toml --plant my_ppr.toml --replan --robustness 0.05 --trials 20
      eectl report robots/prr.toml --conditions
    """
    # numpy and matplotlib: for the report and figures only
    from eectl.reporting.render import REPORT_FILES, Studies, build_reports, robot_files, write_report

    if perturb is None:
        _refuse_if_typed("trials", "counts the plants of {robustness}: give {robustness} too")
    if every and (plant or params):
        raise OptionError("plant" if plant else "sweep", "names one robot's file or parameters: not with {all}")
    studies = Studies(plant, replan, perturb, trials, tuple(params), sweep_exact, conditions)  # checks them
    files = robot_files(robot, every)
    if plant is not None:  # the plant file, read and checked with the robot's before anything is computed
        # sympy: not on a cache hit, nor for --help or --version
        from eectl.model.robot import load_robot
        from eectl.steering.plant import load_plant

        load_plant(plant, load_robot(robot))
    folders = _report_folders(robot, files, every, out)
    for folder in folders.values():
        REPORT_FILES.check(folder)
    worst, warned = 0, False
    with _progress() as progress:
        reports = build_reports(
            files, use_cache=not no_cache, progress=progress, time_limit=time_limit, studies=studies
        )
        for path, result in reports:
            if isinstance(result, EectlError):
                if not every:
                    with _named_as_report_options():
                        raise result
                click.echo(f"eectl: error: {_one_line(result.render(flag))}", err=True)
                worst = max(worst, result.exit_code)
                continue
            folder = folders.get(path) or (out or Path("reports")) / result.robot.lower()
            write_report(folder, result)
            if result.pdf_skipped:  # the HTML is written (exit 0)
                if not warned:
                    click.echo(f"eectl: warning: {result.pdf_skipped}", err=True)
                warned = True
            notes = [f"no plan: {result.plan_error}"] if result.plan_error else []
            notes += [result.replan_missed] if result.replan_missed else []
            click.echo(f"{folder / 'report.html'}" + "".join(f"  ({x})" for x in notes))
    if worst:
        sys.exit(worst)


@main.command(short_help="Monte Carlo: the plan on plants with parameter errors.")
@click.argument("robot_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--perturb",
    type=_bounded("perturb"),
    required=True,
    metavar="P",
    help="Each link mass, inertia, length times U[1-P, 1+P].",
)
@click.option(
    "--trials", type=_bounded("trials", "integer"), default=100, show_default=True, help="Number of plants drawn."
)
@click.option("--replan", is_flag=True, help="Also run each plant with re-planning after every cycle.")
@click.option(
    "--seed", type=_bounded("seed", "integer"), default=0, show_default=True, help="Seed of the plants' factors."
)
@click.option(
    "--tolerance", type=_bounded("tolerance"), help="Within this of q_d and rest counts as reached (default 1e-4)."
)
@click.option(
    "--max-cycles",
    type=_bounded("max_cycles", "integer"),
    help="Re-planning stops after this many cycles (default 20).",
)
@dask_options("trials")
@common_options
@click.option("--json", "as_json", is_flag=True, help="Print robustness.json instead of the table.")
def robustness(
    robot_file,
    perturb,
    trials,
    replan,
    seed,
    tolerance,
    max_cycles,
    scheduler,
    workers,
    out,
    no_cache,
    time_limit,
    as_json,
):
    """Run the file's [steer] plan on TRIALS plants whose link masses, inertias and lengths are each
    off by a factor uniform in [1 - P, 1 + P] (seeded), open loop and with --replan re-planned,
    on Dask workers; writes DIR/robustness.json with the distribution of the final errors.

    \b
    Examples:
      eectl robustness robots/ppr.toml --perturb 0.1 --trials 100 --replan
      eectl robustness robots/ppr.toml --perturb 0.1 --trials 100000 --scheduler tcp://host:8786
    """
    # rich: when a command runs, not for --help or --version
    from eectl.reporting.terminal import robustness_summary

    if scheduler is not None:
        _refuse_if_typed("workers", "is the number of local workers: not with {scheduler}")
    outputs = Outputs(ROBUSTNESS_FILES)
    folder = _checked_folder(out, robot_file, outputs)
    with _progress() as progress, deadline(time_limit, lambda: progress.step):
        doc = cached.cached_robustness(
            robot_file,
            perturb=perturb,
            trials=trials,
            replan=replan,
            seed=seed,
            tolerance=tolerance,
            max_cycles=max_cycles,
            scheduler=scheduler,
            workers=workers,
            use_cache=not no_cache,
            progress=progress,
        )
    text = dumps_json(doc.to_document())
    outputs.write(folder, {"robustness.json": text, **_figure("robustness", doc)})
    click.echo(text.rstrip("\n") if as_json else _summary(robustness_summary, doc))


def _params(ctx, param, values):
    # sympy: not on a cache hit, nor for --help or --version
    from eectl.studies.sweep import parse

    if not values:
        raise click.BadParameter("give at least one NAME=LO:HI:N")
    return [parse(v) for v in values]


@main.command(short_help="Forms and STLC tests over a grid of [parameters] values.")
@click.argument("robot_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--param",
    "params",
    multiple=True,
    callback=_params,
    metavar="NAME=LO:HI:N",
    help="A [parameters] entry or a link value JOINT.FIELD (q3.mass), N values from LO to HI (repeat: a grid).",
)
@click.option("--exact", is_flag=True, help="Also analyse every point as analyze does: exact forms and verdicts.")
@dask_options("points")
@common_options
@click.option("--json", "as_json", is_flag=True, help="Print sweep.json instead of the table.")
def sweep(robot_file, params, exact, scheduler, workers, out, no_cache, time_limit, as_json):
    """For every value of the swept [parameters] of ROBOT_FILE, the form of each choice of q_b and
    the fractions of a configuration grid where condition (26) holds and where Psi is indefinite
    (the input-change test), numerically from one derivation; writes DIR/sweep.json.

    \b
    Example:
      eectl sweep robots/prr.toml --param I2=0.05:2:40 --param I3=0.05:2:40
    """
    # rich: when a command runs, not for --help or --version
    from eectl.reporting.terminal import sweep_summary

    if scheduler is not None:
        _refuse_if_typed("workers", "is the number of local workers: not with {scheduler}")
    outputs = Outputs(SWEEP_FILES)
    folder = _checked_folder(out, robot_file, outputs)
    with _progress() as progress, deadline(time_limit, lambda: progress.step):
        doc = cached.cached_sweep(
            robot_file,
            params,
            exact=exact,
            scheduler=scheduler,
            workers=workers,
            use_cache=not no_cache,
            progress=progress,
        )
    text = dumps_json(doc.to_document())
    outputs.write(folder, {"sweep.json": text, **_figure("sweep", doc)})
    click.echo(text.rstrip("\n") if as_json else _summary(sweep_summary, doc))


@main.command("export-urdf", short_help="Write a robot file's chain as URDF.")
@click.argument("robot_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--out",
    metavar="FILE",
    help="URDF file to write, or a folder (existing, or ending in /) for <name>.urdf, or - for stdout "
    "(default ./<name>.urdf).",
)
def export_urdf(robot_file, out):
    """Write the [[joints]] chain of ROBOT_FILE as URDF, numbers evaluated with its [parameters].

    \b
    Example:
      eectl export-urdf robots/prr.toml --out -
    """
    # sympy: not on a cache hit, nor for --help or --version
    from eectl.model.robot import load_robot
    from eectl.model.urdf_export import write_urdf

    robot = load_robot(robot_file)
    if str(out) == "-":
        click.echo(write_urdf(robot), nl=False)
        return
    name = f"{robot.name.lower()}.urdf"
    # a trailing / names a folder even before it exists (a Path would drop it and write a file of that name)
    target = Path(out or name)
    if target.is_dir() or (out or "").endswith(os.sep):
        target = target / name
    outputs = Outputs((target.name,))
    outputs.check(target.parent)
    outputs.write(target.parent, {target.name: write_urdf(robot)})
    click.echo(str(target))


def _figure(name: str, result) -> dict:
    """``<name>.svg`` and ``<name>.pdf`` of a result of steer --replan, robustness or sweep."""
    # numpy and matplotlib: for the report and figures only
    from eectl.reporting import figures, study_figures

    if name == "replan":
        replan = result.execution.replan
        fig = study_figures.replan_history(replan.history, replan.open_loop_error, replan.tolerance)
    else:
        fig = (study_figures.robustness_histogram if name == "robustness" else study_figures.sweep_map)(result)
    svg, pdf = figures.svg_and_pdf(fig, name)
    return {f"{name}.svg": svg.encode(), f"{name}.pdf": pdf}


#: The files each command writes into its folder: checked before any computation, and the only
#: ones it may write (`eectl.store.files.Outputs`); `eectl report`'s are `eectl.reporting.render.REPORT_FILES`.
ANALYZE_FILES = ("analysis.json",)
STEER_FILES = ("trajectory.csv", "steer.json")
REPLAN_FILES = ("replan.svg", "replan.pdf")  # steer --replan's figure
ROBUSTNESS_FILES = ("robustness.json", "robustness.svg", "robustness.pdf")
SWEEP_FILES = ("sweep.json", "sweep.svg", "sweep.pdf")


def _checked_folder(out, robot_file: Path, outputs) -> Path:
    """The output folder, --out or reports/<name lowercased>/, refused (exit 2) before any
    computation unless every file of ``outputs`` can be written there."""
    folder = out if out is not None else Path("reports") / _robot_name(robot_file).lower()
    outputs.check(folder)
    return folder


def _report_folders(robot: Path, files: list, every: bool, out) -> dict:
    """The folder of each robot file's report (robot file -> folder); with --all, the files whose
    name cannot be read are left out (their own error comes with their report)."""
    if not every:
        return {robot: out if out is not None else Path("reports") / _robot_name(robot).lower()}
    # numpy and matplotlib: for the report and figures only
    from eectl.reporting.render import declared_name

    names = {file: declared_name(file) for file in files}
    return {file: (out or Path("reports")) / name.lower() for file, name in names.items() if _is_name(name)}


def _is_name(name) -> bool:
    """A robot's name as robot-format.md allows it: a folder name."""
    return isinstance(name, str) and re.fullmatch(r"[A-Za-z0-9_-]+", name) is not None


def _robot_name(robot_file: Path) -> str:
    """The ``name`` of a robot file, read as TOML without sympy where it can be (a cached result
    needs only the file's bytes); else the file is loaded, which refuses a bad one (exit 2)."""
    if not str(robot_file).lower().endswith(".urdf"):
        with contextlib.suppress(UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError):
            name = tomllib.loads(read_robot_bytes(robot_file).decode("utf-8")).get("name")
            if _is_name(name):
                return name
    # sympy: not on a cache hit, nor for --help or --version
    from eectl.model.robot import load_robot

    return load_robot(robot_file).name

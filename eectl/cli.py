"""The command line: a thin shell over the library (``eectl analyze|steer|report|export-urdf``).

Every failure is one line on stderr, ``eectl: error: ...``, with exit status
2 (bad input or usage) or 1 (a computation that failed), never a traceback;
``EECTL_DEBUG=1`` shows the traceback of an internal error.
"""

from __future__ import annotations

import functools
import math
import os
import sys
import warnings
from pathlib import Path

import click

from eectl import __version__
from eectl.budget import DEFAULT_TIME_LIMIT, OPTION_VALUE_PROBLEM, deadline, option_values_ok
from eectl.errors import BadInputError, EectlError, flag


class _Progress:
    """Progress on stderr; remembers the step, for the message of a deadline."""

    def __init__(self):
        self.step = "starting"

    def __call__(self, message: str) -> None:
        self.step = message
        click.echo(f"eectl: {message}", err=True)


def _fail(message: str, code: int):
    click.echo("eectl: error: " + " ".join(str(message).split()), err=True)
    sys.exit(code)


class _Eectl(click.Group):
    """The group, with one-line errors for usage mistakes and for anything that escapes a command."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        debug = bool(os.environ.get("EECTL_DEBUG"))
        if not debug:
            # NaN and overflow are handled where they arise; numpy's warnings would break the one-line promise
            warnings.simplefilter("ignore", RuntimeWarning)
        try:
            code = super().main(args, "eectl", complete_var, standalone_mode=False, **extra)
        except click.UsageError as error:
            hint = f" (see '{error.ctx.command_path} --help')" if error.ctx else ""
            _fail(error.format_message() + hint, 2)
        except click.ClickException as error:
            _fail(error.format_message(), error.exit_code)
        except click.Abort:
            _fail("interrupted", 130)
        except EectlError as error:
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
        sys.exit(code or 0)


def _names(ctx, param, value):
    if value is None:
        return None
    names = tuple(v.strip() for v in value.split(",") if v.strip())
    if not names:
        raise click.BadParameter("expected comma-separated coordinate names")
    return names


def _numbers(ctx, param, value):
    """Comma-separated finite numbers of at most 1e6 in size."""
    if value is None:
        return None
    try:
        numbers = tuple(float(v) for v in value.split(","))
    except ValueError:
        raise click.BadParameter("expected comma-separated numbers, e.g. 0,0.5,0") from None
    if not option_values_ok(numbers):
        raise click.BadParameter(OPTION_VALUE_PROBLEM)
    return numbers


def _positive(ctx, param, value):
    if value is not None and not (math.isfinite(value) and value > 0):
        raise click.BadParameter(f"must be a positive finite number, got {value:g}")
    return value


def _folder(ctx, param, value):
    if value is None:
        return None
    if not value.strip():
        raise click.BadParameter("an empty folder name (use --out . for the current folder)")
    return Path(value)


def common_options(command):
    """--out, --no-cache and --time-limit, shared by every command."""
    options = [
        click.option("--out", callback=_folder, metavar="DIR", help="Output folder (default reports/<name>/)."),
        click.option("--no-cache", is_flag=True, help="Recompute everything (and refresh the cache)."),
        click.option(
            "--time-limit",
            type=float,
            default=DEFAULT_TIME_LIMIT,
            show_default=True,
            callback=_positive,
            help="Seconds a robot's computation may take before it is stopped (exit 1).",
        ),
    ]
    return functools.reduce(lambda c, option: option(c), reversed(options), command)


@click.group(cls=_Eectl)
@click.version_option(__version__, prog_name="eectl")
def main():
    """Analysis and steering of redundant robots driven by end-effector forces."""


@main.command(short_help="Dynamics, linearization, forms, STLC and Brockett of a robot.")
@click.argument("robot_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--passive", callback=_names, help="Passive coordinates q_b, comma-separated (default: every choice).")
@click.option(
    "--grid",
    type=click.IntRange(2, 100_000),
    default=101,
    show_default=True,
    help="Grid points per coordinate for the controllability test.",
)
@click.option("--symbolic", is_flag=True, help="Keep the [parameters] as symbols in the printed expressions.")
@common_options
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON instead of a table.")
def analyze(robot_file, passive, grid, symbolic, out, no_cache, time_limit, as_json):
    """Dynamics, partial feedback linearization, forms, STLC and Brockett for ROBOT_FILE."""
    from eectl.files import dumps_json
    from eectl.pipeline import cached_analysis
    from eectl.text import analysis_summary

    _check_writable(out or Path("reports"))
    progress = _Progress()
    with deadline(time_limit, lambda: progress.step):
        result = cached_analysis(
            robot_file, grid=grid, passive=passive, symbolic=symbolic, use_cache=not no_cache, progress=progress
        )
    text = dumps_json(result.to_document())
    _write(out or Path("reports") / result.robot.lower(), {"analysis.json": text})
    click.echo(text.rstrip("\n") if as_json else analysis_summary(result))


@main.command(short_help="Plan the two-phase reconfiguration and verify it on the full model.")
@click.argument("robot_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--start", callback=_numbers, help="q at the start, comma-separated (default [steer].start or zeros).")
@click.option("--start-velocity", callback=_numbers, help="q' at the start (default [steer].start_velocity or zeros).")
@click.option("--goal", callback=_numbers, help="q at the goal, reached with q' = 0 (default [steer].goal).")
@click.option("--passive", callback=_names, help="Passive coordinates q_b (default [steer].passive, else chosen).")
@click.option(
    "--cycle-time", type=float, callback=_positive, help="Duration T2 = 4 delta of one rectangular cycle (default 8 s)."
)
@click.option("--max-accel", callback=_numbers, help="Bounds on the cycle amplitudes |U_i| (default 1 each).")
@click.option("--phase1-gain", callback=_numbers, help="Bounds gamma_i on |u_i| in phase 1 (default --max-accel).")
@click.option("--dt", type=float, callback=_positive, help="Sampling step of trajectory.csv (default 0.01 s).")
@click.option("--fastest", is_flag=True, help="Use the shortest cycle time for which the task is feasible.")
@common_options
@click.option("--json", "as_json", is_flag=True, help="Print steer.json, with the timing, instead of a summary.")
def steer(robot_file, out, no_cache, time_limit, as_json, **given):
    """Plan the two-phase reconfiguration of Sect. 5-6 and verify it on the full model."""
    from eectl.files import dumps_json
    from eectl.pipeline import cached_steer
    from eectl.text import steer_summary

    _check_writable(out or Path("reports"))
    progress = _Progress()
    with deadline(time_limit, lambda: progress.step):
        result = cached_steer(robot_file, use_cache=not no_cache, progress=progress, **given)
    doc = result.to_document()
    # trajectory.csv first: steer.json, which describes it, lands last
    _write(
        out or Path("reports") / result.robot.lower(),
        {"trajectory.csv": result.trajectory_csv, "steer.json": dumps_json(doc)},
    )
    # --json: steer.json with the seconds spent (not in the file, so that it is reproducible byte for byte)
    click.echo(dumps_json({**doc, "timing": dict(result.timing)}).rstrip("\n") if as_json else steer_summary(result))


@main.command(short_help="HTML and PDF report of a robot (or of every robot in a folder).")
@click.argument("robot", type=click.Path(path_type=Path))
@click.option("--all", "every", is_flag=True, help="ROBOT is a folder: report every *.toml in it.")
@common_options
def report(robot, every, out, no_cache, time_limit):
    """HTML and PDF report (Figs. 3-7, tables, reproduction of the paper) for ROBOT, or every robot in a folder.

    With --all, --out is the parent of the <name>/ folders (default reports/); a
    robot that fails is reported on its own line and the others are written.
    """
    from eectl.render import build_reports, robot_files

    files = robot_files(robot, every)
    _check_writable(out or Path("reports"))
    progress = _Progress()
    worst, warned = 0, False
    for _, result in build_reports(files, use_cache=not no_cache, progress=progress, time_limit=time_limit):
        if isinstance(result, EectlError):
            if not every:
                raise result
            click.echo(f"eectl: error: {' '.join(result.render(flag).split())}", err=True)
            worst = max(worst, result.exit_code)
            continue
        folder = (out or Path("reports")) / result.robot.lower() if every or out is None else out
        _write(folder, result.files)
        if result.pdf_skipped:  # the HTML is written (exit 0); a PDF of an earlier run would not match it
            (folder / "report.pdf").unlink(missing_ok=True)
            if not warned:
                click.echo(f"eectl: warning: {result.pdf_skipped}", err=True)
            warned = True
        click.echo(f"{folder / 'report.html'}" + (f"  (no plan: {result.plan_error})" if result.plan_error else ""))
    if worst:
        sys.exit(worst)


@main.command("export-urdf", short_help="Write a robot file's chain as URDF.")
@click.argument("robot_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--out",
    type=click.Path(path_type=Path),
    metavar="FILE",
    help="URDF file to write, or a folder for <name>.urdf, or - for stdout (default ./<name>.urdf).",
)
def export_urdf(robot_file, out):
    """Write the [[joints]] chain of ROBOT_FILE as URDF, numbers evaluated with its [parameters]."""
    from eectl.robot import load_robot
    from eectl.urdf import write_urdf

    robot = load_robot(robot_file)
    text = write_urdf(robot)
    if str(out) == "-":
        click.echo(text, nl=False)
        return
    target = out or Path(f"{robot.name.lower()}.urdf")
    if target.is_dir():
        target = target / f"{robot.name.lower()}.urdf"
    _write(target.parent, {target.name: text})
    click.echo(str(target))


def _check_writable(folder: Path) -> None:
    """Refuse, before any computation, an output folder that cannot be created or written (exit 2)."""
    existing = Path(folder)
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if existing.exists() and not existing.is_dir():
        raise BadInputError(f"--out: {existing} is not a folder")
    if not os.access(existing if str(existing) else ".", os.W_OK | os.X_OK):
        raise BadInputError(f"--out: cannot write in {existing}")


def _write(folder: Path, files: dict) -> None:
    """Write the files of one result together (staged, then renamed); an unwritable folder is bad input."""
    from eectl.files import write_set

    try:
        write_set(folder, {name: data if isinstance(data, bytes) else data.encode() for name, data in files.items()})
    except OSError as error:
        raise BadInputError(f"--out: cannot write in {folder} ({error.strerror})") from None

"""The command line: a thin shell over the library (``eectl analyze|steer|report``)."""

from __future__ import annotations

import functools
import json
import sys
from pathlib import Path

import click

from eectl import __version__
from eectl.errors import BadInputError, EectlError


def _progress(message: str) -> None:
    click.echo(f"eectl: {message}", err=True)


def reports_errors(command):
    """Report eectl's own errors in one message with their exit status, no traceback."""

    @functools.wraps(command)
    def wrapper(*args, **kwargs):
        try:
            return command(*args, **kwargs)
        except EectlError as error:
            click.echo(f"eectl: error: {error}", err=True)
            sys.exit(error.exit_code)

    return wrapper


def _names(ctx, param, value):
    if value is None:
        return None
    names = tuple(v.strip() for v in value.split(",") if v.strip())
    if not names:
        raise click.BadParameter("expected comma-separated coordinate names")
    return names


@click.group()
@click.version_option(__version__, prog_name="eectl")
def main():
    """Analysis and steering of redundant robots driven by end-effector forces."""


@main.command()
@click.argument("robot_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--passive", callback=_names, help="Passive coordinates q_b, comma-separated (default: every choice).")
@click.option("--grid", type=click.IntRange(2, 100_000), default=101, show_default=True,
              help="Grid points per coordinate for the controllability test.")
@click.option("--symbolic", is_flag=True, help="Keep the [parameters] as symbols in the printed expressions.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), help="Output folder (default reports/<name>/).")
@click.option("--no-cache", is_flag=True, help="Recompute everything (and refresh the cache).")
@click.option("--json", "as_json", is_flag=True, help="Print the result as JSON instead of a table.")
@reports_errors
def analyze(robot_file, passive, grid, symbolic, out, no_cache, as_json):
    """Dynamics, partial feedback linearization, forms, STLC and Brockett for ROBOT_FILE."""
    from eectl.files import dumps_json
    from eectl.pipeline import cached_analysis
    from eectl.text import analysis_summary

    doc = cached_analysis(robot_file, grid=grid, passive=passive, symbolic=symbolic,
                          use_cache=not no_cache, progress=_progress)
    _write(out or Path("reports") / doc["robot"].lower(), {"analysis.json": dumps_json(doc)})
    click.echo(dumps_json(doc).rstrip("\n") if as_json else analysis_summary(doc))


def _numbers(ctx, param, value):
    if value is None:
        return None
    try:
        return tuple(float(v) for v in value.split(","))
    except ValueError:
        raise click.BadParameter("expected comma-separated numbers, e.g. 0,0.5,0") from None


@main.command()
@click.argument("robot_file", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--start", callback=_numbers, help="q at the start, comma-separated (default [steer].start or zeros).")
@click.option("--start-velocity", callback=_numbers, help="q' at the start (default [steer].start_velocity or zeros).")
@click.option("--goal", callback=_numbers, help="q at the goal, reached with q' = 0 (default [steer].goal).")
@click.option("--passive", callback=_names, help="Passive coordinates q_b (default [steer].passive, else chosen).")
@click.option("--cycle-time", type=float, help="Duration T2 = 4 delta of one rectangular cycle (default 8 s).")
@click.option("--max-accel", callback=_numbers, help="Bounds on the cycle amplitudes |U_i| (default 1 each).")
@click.option("--phase1-gain", callback=_numbers, help="Bounds gamma_i on |u_i| in phase 1 (default --max-accel).")
@click.option("--dt", type=float, help="Sampling step of trajectory.csv (default 0.01 s).")
@click.option("--fastest", is_flag=True, help="Use the shortest cycle time for which the task is feasible.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), help="Output folder (default reports/<name>/).")
@click.option("--no-cache", is_flag=True, help="Recompute everything (and refresh the cache).")
@click.option("--json", "as_json", is_flag=True, help="Print steer.json instead of a summary.")
@reports_errors
def steer(robot_file, out, no_cache, as_json, **given):
    """Plan the two-phase reconfiguration of Sect. 5-6 and verify it on the full model."""
    from eectl.files import dumps_json
    from eectl.pipeline import cached_steer
    from eectl.text import steer_summary

    doc, csv = cached_steer(robot_file, use_cache=not no_cache, progress=_progress, **given)
    _write(out or Path("reports") / doc["robot"].lower(), {"steer.json": dumps_json(doc), "trajectory.csv": csv})
    click.echo(dumps_json(doc).rstrip("\n") if as_json else steer_summary(doc))


@main.command()
@click.argument("robot", type=click.Path(path_type=Path))
@click.option("--all", "every", is_flag=True, help="ROBOT is a folder: report every *.toml in it.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path),
              help="Output folder (default reports/<name>/; with --all, the parent of the <name>/ folders, default reports/).")
@click.option("--no-cache", is_flag=True, help="Recompute everything (and refresh the cache).")
@reports_errors
def report(robot, every, out, no_cache):
    """HTML and PDF report (Figs. 3-7, tables, reproduction of the paper) for ROBOT, or every robot in a folder."""
    from eectl.report import build_reports, robot_files

    for result in build_reports(robot_files(robot, every), use_cache=not no_cache, progress=_progress):
        folder = (out or Path("reports")) / result.robot.lower() if every or out is None else out
        _write(folder, result.files)
        click.echo(f"{folder / 'report.html'}" + (f"  (no plan: {result.plan_error})" if result.plan_error else ""))


def _write(folder: Path, files: dict) -> None:
    """Write each output file atomically; an unwritable folder is bad input (exit 2)."""
    from eectl.files import atomic_write_bytes

    for name, data in files.items():
        try:
            atomic_write_bytes(folder / name, data if isinstance(data, bytes) else data.encode())
        except OSError as error:
            raise BadInputError(f"--out: cannot write {folder / name} ({error.strerror})") from None

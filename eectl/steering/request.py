"""What `eectl steer` is asked: its options resolved from the command line and the file's
[steer] table, and whether the cycles of Sect. 5 can steer the robot at all (both checked before
any computation)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eectl.errors import ComputationError, OptionError
from eectl.limits import MAX_SAMPLES
from eectl.model.robot import Robot
from eectl.options import bounded
from eectl.steering.constants import OPTION_LIMITS


@dataclass(frozen=True)
class SteerOptions:
    """Everything that changes the result of `eectl steer` (resolved from the CLI and [steer])."""

    start: tuple[float, ...]
    start_velocity: tuple[float, ...]
    goal: tuple[float, ...]
    passive: tuple[str, ...] | None
    cycle_time: float
    max_accel: tuple[float, ...]
    phase1_gain: tuple[float, ...]
    dt: float = 0.01
    fastest: bool = False


def resolve_options(robot: Robot, **given) -> SteerOptions:
    """Command-line values over the file's [steer] table over the defaults; checks lengths.

    A start given without a start velocity starts at rest: the file's
    start_velocity belongs to the file's start.
    """
    n, m, d = robot.n, robot.m, robot.steer

    def pick(name, default):
        value = given.get(name)
        return value if value is not None else (getattr(d, name) if getattr(d, name) is not None else default)

    if given.get("start") is not None and given.get("start_velocity") is None:
        given = {**given, "start_velocity": (0.0,) * n}  # the file's start velocity goes with its start
    goal = pick("goal", None)
    if goal is None:
        raise OptionError("goal", "no goal given, and the robot file has no [steer].goal")
    max_accel = pick("max_accel", (1.0,) * m)
    options = SteerOptions(
        start=tuple(pick("start", (0.0,) * n)),
        start_velocity=tuple(pick("start_velocity", (0.0,) * n)),
        goal=tuple(goal),
        passive=pick("passive", None),
        cycle_time=float(pick("cycle_time", 8.0)),
        max_accel=tuple(max_accel),
        phase1_gain=tuple(pick("phase1_gain", max_accel)),
        dt=float(given["dt"] if given.get("dt") is not None else 0.01),
        fastest=bool(given.get("fastest")),
    )
    for name, length in [("start", n), ("start_velocity", n), ("goal", n), ("max_accel", m), ("phase1_gain", m)]:
        value = getattr(options, name)
        if len(value) != length:
            raise OptionError(name, f"expected {length} values, got {len(value)}")
        if not all(np.isfinite(value)) or max(abs(x) for x in value) > OPTION_LIMITS[name][1]:
            raise OptionError(name, f"values must be finite, at most {OPTION_LIMITS[name][1]:g} in size")
    for name in ("max_accel", "phase1_gain"):
        if min(getattr(options, name)) < OPTION_LIMITS[name][0]:
            raise OptionError(name, f"values must be at least {OPTION_LIMITS[name][0]:g}")
    for name in ("cycle_time", "dt"):  # the file's cycle time too
        bounded(name, getattr(options, name))
    if options.cycle_time / options.dt > MAX_SAMPLES:
        raise OptionError(
            "dt",
            f"one cycle of {{cycle_time}} would take {options.cycle_time / options.dt:.3g} samples "
            f"(at most {MAX_SAMPLES:,} in all); use a larger {{dt}}",
        )
    if options.passive is not None:
        robot.passive_indices(options.passive)
    return options


def check_steerable(robot: Robot) -> None:
    """Refuse, before any computation, a robot the cycles of Sect. 5 cannot steer: a rectangular cycle
    moves two active coordinates (m = 2) to displace one passive coordinate (n - m = 1)."""
    n, m = robot.n, robot.m
    if n - m != 1 or m != 2:
        need = "two inputs" if m < 2 else "m = 2 inputs and one passive coordinate"
        raise ComputationError(
            f"the rectangular cycles of Sect. 5 (phase 2) need {need}; this robot has n = {n}, m = {m} "
            f"(its structure is decided by eectl analyze)"
        )

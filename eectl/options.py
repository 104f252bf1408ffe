"""The values of options, checked alike on the command line and in Python, before any work.

One function per kind of value: each takes the option's name (a name of `eectl.errors.OPTIONS`)
and the value as given (the text the command line read, or a Python object), and returns it
normalized, or raises `OptionError` saying what is accepted.  Values that depend on the robot
(the length of ``goal``, the names of ``passive``) are checked where the robot is read, also
before any computation (`eectl.steering.request.resolve_options`).
"""

from __future__ import annotations

import math
import numbers
import os
import re
from pathlib import Path

from eectl.errors import OptionError
from eectl.limits import MAX_OPTION_VALUE, OPTION_VALUE_PROBLEM

#: A number as the command line takes it: ASCII digits, no underscores (Python's float would
#: read "1_0" as 10 and a fullwidth "１" as 1).
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?|[+-]?(?:inf|infinity|nan)", re.IGNORECASE | re.ASCII)
_INTEGER = re.compile(r"[+-]?\d+", re.ASCII)
#: Longest name of one folder or file in a path, and longest path, in bytes (Linux's NAME_MAX
#: and PATH_MAX; macOS has the same NAME_MAX and a shorter PATH_MAX, which the system refuses).
NAME_MAX, PATH_MAX = 255, 4096
#: The address schemes of Dask's comms (`distributed.comm.registry`); none means tcp.
SCHEMES = ("tcp", "tls", "ucx", "ws", "wss", "inproc")
_HOST_PORT = re.compile(r"(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9](?:[A-Za-z0-9.-]*[A-Za-z0-9])?)(?::(\d{1,5}))?")

#: The accepted range of each option that is one integer.
INTEGERS = {
    "grid": (2, 100_000),
    "seed": (0, 2**63 - 1),
    "max_cycles": (1, 1000),
    "trials": (1, 10**7),
    "workers": (1, 256),
}
#: The accepted range of each option that is one real number, and its unit (SI): the noise's
#: standard deviation, the re-planning tolerance, P of the robustness study (below 0.5: a
#: factor 1 - P stays above 0.5), the cycle time T2, the sampling step and the time limit
#: (past 10^6 s the system's interval timer overflows on some platforms; below 1 ms it is 0).
REALS = {
    "noise": (0.0, 1e3, ""),
    "tolerance": (1e-12, 1.0, ""),
    "perturb": (0.0, 0.5, ""),
    "cycle_time": (1e-3, 1e3, " s"),
    "dt": (1e-5, 1e2, " s"),
    "time_limit": (1e-3, 1e6, " s"),
}


def shown(value, width=40) -> str:
    """``repr(value)``, cut to about ``width`` characters (a value of 5,000 digits stays one short line)."""
    if isinstance(value, int) and value.bit_length() > 10_000:  # repr() refuses past 4300 digits
        return f"an integer of {value.bit_length() * math.log10(2):.0f} digits"
    text = repr(value)
    if len(text) <= width:
        return text
    return f"{text[: width // 2]}... ({len(value) if isinstance(value, str) else len(text)} characters)"


def bounded(kind, value, option=None):
    """An option of `INTEGERS` or `REALS` (``kind``), named ``option`` (default ``kind``) if refused."""
    option = option or kind
    if kind in INTEGERS:
        return integer(option, value, *INTEGERS[kind])
    lo, hi, unit = REALS[kind]
    return real(option, value, lo, hi, unit=unit, below_hi=kind == "perturb")


def real(option, value, lo, hi, *, unit="", below_hi=False) -> float:
    """A finite real number in [lo, hi] (in [lo, hi) with ``below_hi``), from a number or its text."""
    x = _number(option, value, "a number")
    if isinstance(x, int) and abs(x) > 10**300:  # float() of it would overflow
        x = math.copysign(math.inf, x)
    x = float(x)
    if not (lo <= x <= hi and not (below_hi and x == hi)):  # NaN fails every comparison
        raise OptionError(option, f"must lie in [{lo:g}, {hi:g}{')' if below_hi else ']'}{unit}, got {shown(value)}")
    return x


def integer(option, value, lo, hi) -> int:
    """An integer in [lo, hi], from an int or its text (not a float, not a bool)."""
    x = _number(option, value, "an integer")
    if not isinstance(x, numbers.Integral) or not lo <= x <= hi:
        raise OptionError(option, f"must be an integer in [{_spelt(lo)}, {_spelt(hi)}], got {shown(value)}")
    return int(x)


def _spelt(n: int) -> str:
    """An integer bound as the README writes it: 10^7, 2^63 - 1, 256."""
    if n == 2**63 - 1:
        return "2^63 - 1"
    return f"10^{len(str(n)) - 1}" if n >= 10**6 and str(n).rstrip("0") == "1" else str(n)


def reals(option, values, given=None) -> tuple[float, ...]:
    """A non-empty sequence of finite numbers of at most `eectl.limits.MAX_OPTION_VALUE` in size
    (``given``: the text they were read from, for the message); the lengths and ranges of each
    option are the robot's."""
    given = values if given is None else given
    if isinstance(values, str | bytes) or not _iterable(values) or not (items := tuple(values)):
        raise OptionError(option, f"expected numbers, got {shown(given)}")
    try:
        return tuple(real(option, x, -MAX_OPTION_VALUE, MAX_OPTION_VALUE) for x in items)
    except OptionError as error:
        if error.problem.startswith("must lie in"):
            raise OptionError(option, OPTION_VALUE_PROBLEM) from None
        raise OptionError(option, f"expected numbers, got {shown(given)}") from None


def reals_text(option, text) -> tuple[float, ...]:
    """`reals` of comma-separated numbers (the command line's ``--goal 0,0.5,0``)."""
    return reals(option, text.split(","), text)


def names(option, value) -> tuple[str, ...]:
    """Coordinate names: ``"q1,q2"`` or a sequence of non-empty strings."""
    if isinstance(value, str):
        found = tuple(x.strip() for x in value.split(",") if x.strip())
    elif _iterable(value):
        found = tuple(value)
    else:
        found = ()
    if not found or not all(isinstance(x, str) and x.strip() == x and x for x in found):
        raise OptionError(option, f"expected coordinate names, got {shown(value)}")
    return found


def switch(option, value) -> bool:
    """A yes or no (a bool, or numpy's)."""
    if not isinstance(value, bool) and type(value).__name__ != "bool_":
        raise OptionError(option, f"expected True or False, got {shown(value)}")
    return bool(value)


def path(option, value) -> Path:
    """A file or folder name the system can take: a non-empty str or path, no NUL, each part at most
    `NAME_MAX` bytes and the whole at most `PATH_MAX` (checked as text: nothing is opened)."""
    if not isinstance(value, str | os.PathLike):
        raise OptionError(option, f"expected a file or folder name, got {shown(value)}")
    text = os.fspath(value)
    if not isinstance(text, str) or not text.strip():
        raise OptionError(option, f"expected a file or folder name, got {shown(value)}")
    if "\0" in text:
        raise OptionError(option, f"{shown(text)} holds a NUL character")
    encoded = os.fsencode(text)
    if len(encoded) > PATH_MAX:
        raise OptionError(option, f"a name of {len(encoded):,} bytes (at most {PATH_MAX:,})")
    if (longest := max(map(len, encoded.split(b"/")))) > NAME_MAX:
        raise OptionError(option, f"a folder or file name of {longest:,} bytes in {shown(text)} (at most {NAME_MAX})")
    return Path(text)


def address(option, value) -> str:
    """The address of a Dask scheduler, by its syntax (whether it answers is seen on connecting):
    ``tcp://host:port`` and the other schemes of `SCHEMES`, ``host:port``, ``inproc://...``, or
    ``inprocess`` (threads in this process)."""
    if not isinstance(value, str):
        raise OptionError(option, f"expected an address such as tcp://host:8786, got {shown(value)}")
    scheme, sep, rest = value.partition("://")
    if not sep:
        scheme, rest = "tcp", value
    if value == "inprocess" or (scheme == "inproc" and rest and rest.isprintable() and " " not in rest):
        return value
    if scheme not in SCHEMES:
        raise OptionError(option, f"{shown(value)}: unknown scheme {shown(scheme)} (Dask's: {', '.join(SCHEMES)})")
    m = _HOST_PORT.fullmatch(rest)
    if not m or (m[2] is not None and not 1 <= int(m[2]) <= 65535):
        raise OptionError(option, f"{shown(value)} is not HOST:PORT (e.g. tcp://10.0.0.5:8786)")
    return value


def _number(option, value, kind):
    """``value`` as a Python number: the text of one, or a real number (numpy's too), not a bool."""
    if isinstance(value, str):
        text = value.strip()
        if _INTEGER.fullmatch(text):
            # beyond 4300 digits Python refuses int(); such a number is past every bound anyway
            return int(text) if len(text) <= 400 else (-1 if text[0] == "-" else 1) * 10**400
        if _NUMBER.fullmatch(text):
            return float(text)
    elif isinstance(value, numbers.Real) and not isinstance(value, bool):
        return value
    raise OptionError(option, f"expected {kind}, got {shown(value)}")


def _iterable(value) -> bool:
    try:
        iter(value)
    except TypeError:
        return False
    return True


#: The options of how a plan is run after its verification (`eectl.steering.plant.Execution`).
RUN_OPTIONS = ("noise", "seed", "hold", "replan", "tolerance", "max_cycles")


def execution(given: dict) -> dict:
    """The options of `RUN_OPTIONS` as given (None: left out), each checked, and checked together:
    ``seed`` is the seed of the noise, ``tolerance`` and ``max_cycles`` are re-planning's."""
    out = {k: switch(k, v) if k in ("hold", "replan") else bounded(k, v) for k, v in given.items() if v is not None}
    if "seed" in out and not out.get("noise"):
        raise OptionError("seed", "seeds the measurement noise: give {noise} too")
    for k in ("tolerance", "max_cycles"):
        if k in out and not out.get("replan"):
            raise OptionError(k, "is a setting of re-planning: give {replan} too")
    return out


def robustness(*, perturb, trials, replan=False, seed=0, tolerance=None, max_cycles=None, scheduler=None, workers=2):
    """The options of `eectl.studies.robustness.robustness`, each checked and normalized (so that they key
    the cache as the command line's do); ``max_cycles`` needs ``replan``."""
    replan = switch("replan", replan)
    if max_cycles is not None and not replan:
        raise OptionError("max_cycles", "is a setting of re-planning: give {replan} too")
    return {
        "perturb": bounded("perturb", perturb),
        "trials": bounded("trials", trials),
        "replan": replan,
        "seed": bounded("seed", seed),
        "tolerance": None if tolerance is None else bounded("tolerance", tolerance),
        "max_cycles": None if max_cycles is None else bounded("max_cycles", max_cycles),
        "scheduler": None if scheduler is None else address("scheduler", scheduler),
        "workers": bounded("workers", workers),
    }

"""Error types.

Bad input subclasses :class:`ValueError` and makes the CLI exit with status 2;
a computation that cannot reach its goal makes it exit with status 1.

A message names an option by a placeholder, ``{cycle_time}``: the front end says how it is
spelt (``--cycle-time`` on the command line, ``cycle_time`` in Python), so that only the CLI
speaks of flags.
"""

import re

#: The options a message may name, as ``{name}`` (see `EectlError.render`).
OPTIONS = (
    "goal",
    "start",
    "start_velocity",
    "passive",
    "cycle_time",
    "max_accel",
    "phase1_gain",
    "dt",
    "grid",
    "time_limit",
    "all",
    "plant",
    "noise",
    "seed",
    "tolerance",
    "max_cycles",
    "perturb",
    "trials",
    "scheduler",
    "param",
    "replan",
    "robustness",
    "sweep",
    "sweep_exact",
    "exact",
    "workers",
    "symbolic",
    "conditions",
    "fastest",
    "hold",
    "out",
    "cache",
)
_PLACEHOLDER = re.compile(r"\{(" + "|".join(OPTIONS) + r")\}")


def flag(option: str) -> str:
    """An option as the command line spells it: ``cycle_time`` -> ``--cycle-time``."""
    return "--" + option.replace("_", "-")


class EectlError(Exception):
    """Base of every error eectl reports to the user without a traceback."""

    exit_code = 1

    @property
    def template(self) -> str:
        """The message with its ``{option}`` placeholders."""
        return super().__str__()

    def render(self, spell=lambda name: name) -> str:
        """The message, each ``{option}`` spelt by ``spell`` (the CLI: `flag`)."""
        return _PLACEHOLDER.sub(lambda m: spell(m.group(1)), self.template)

    def __str__(self) -> str:
        return self.render()


class BadInputError(EectlError, ValueError):
    """Input that eectl refuses before computing anything (exit status 2)."""

    exit_code = 2


class OptionError(BadInputError):
    """A value of an option (``option``, a name of `OPTIONS`) that is refused."""

    def __init__(self, option: str, problem: str):
        self.option = option
        self.problem = problem
        super().__init__(f"{{{option}}}: {problem}")

    def __reduce__(self):
        return type(self), (self.option, self.problem)


class ExpressionError(BadInputError):
    """An expression outside the grammar of robot files."""


class RobotFileError(BadInputError):
    """A robot file that is not valid: names the file and the key."""

    def __init__(self, path, key, problem):
        self.path = str(path)
        self.key = key
        self.problem = problem
        where = f"{self.path}: {key}: " if key else f"{self.path}: "
        super().__init__(where + problem)

    def __reduce__(self):
        # Rebuilt from its three arguments, so that it crosses process boundaries
        # (the workers of `eectl report --all`).
        return type(self), (self.path, self.key, self.problem)


class ComputationError(EectlError):
    """A numerical or symbolic step that failed (exit status 1): says why."""


class SingularConfigurationError(ComputationError):
    """The feedback (7) is undefined: the rank condition (5) fails."""


class UnreachableGoalError(ComputationError):
    """The steering problem has no solution under the given bounds."""


class DeadlineExceeded(ComputationError):
    """A computation ran past its time limit (exit status 1): says which step it was on."""


class ModelNote(UserWarning):
    """What a model leaves out of the file it was read from (a URDF's joint damping): a warning,
    which the command line prints as one ``eectl:`` line on stderr once the input is accepted."""

"""Error types.

Bad input subclasses :class:`ValueError` and makes the CLI exit with status 2;
a computation that cannot reach its goal makes it exit with status 1.
"""


class EectlError(Exception):
    """Base of every error eectl reports to the user without a traceback."""

    exit_code = 1


class BadInputError(EectlError, ValueError):
    """Input that eectl refuses before computing anything (exit status 2)."""

    exit_code = 2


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

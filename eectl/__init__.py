"""eectl: redundant robots under end-effector commands (De Luca, Mattone, Oriolo).

From Python (a notebook)::

    import eectl
    a = eectl.analyze("robots/ppr.toml")      # cached like `eectl analyze`
    a.partition("q2").form                     # 'caplygin'
    a.partition("q2").stlc.verdict             # 'holds'
"""

__version__ = "0.1.0"


def analyze(path, *, grid: int = 101, passive=None, symbolic: bool = False, cache: bool = True):
    """`eectl analyze` as a function: the typed `eectl.results.Analysis` of a robot file.

    Bad input raises `eectl.errors.RobotFileError` or `BadInputError` (the CLI's exit 2), a
    failed computation `ComputationError` (exit 1).  Nothing is written but the cache entry.
    """
    from eectl.errors import OptionError
    from eectl.pipeline import cached_analysis

    if isinstance(passive, str):
        passive = tuple(x.strip() for x in passive.split(",") if x.strip())
    if not isinstance(grid, int) or isinstance(grid, bool) or not 2 <= grid <= 100_000:
        raise OptionError("grid", f"{grid!r} is not an integer from 2 to 100000")
    return cached_analysis(path, grid=grid, passive=tuple(passive) if passive else None, symbolic=symbolic,
                           use_cache=cache)

"""Defaults that more than one stage uses, in one place (python-control's ``config.defaults``)."""

#: Points per coordinate of the configuration grid of the controllability test (``--grid``): the
#: analysis that ``analyze`` writes by default and that ``steer``, ``report`` and ``robustness`` read.
GRID = 101

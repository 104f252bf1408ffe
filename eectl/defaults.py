"""Defaults that more than one stage uses, in one place (python-control's ``config.defaults``)."""

#: Points per coordinate of the configuration grid of the controllability test (``--grid``): the
#: analysis that ``analyze`` writes by default and that ``steer``, ``report`` and ``robustness`` read.
GRID = 101
#: The names of the paper's inputs, the end-effector force F = (Fx, Fy) (robot-format.md, [actuation]).
TIP_FORCE = ("Fx", "Fy")
#: Points of that grid in all, at most: over d coordinates it has min(GRID, GRID_BUDGET^(1/d)) points
#: per coordinate (101^2 for the paper's robots; 63^3, 22^4, 12^5 for chains with one free joint,
#: whose psi depends on n - 1 coordinates: 101^4 took 150 s a partition of a 5-joint chain, for
#: fractions that no verdict uses).
GRID_BUDGET = 250_000

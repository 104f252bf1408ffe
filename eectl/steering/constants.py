"""Every constant of the steering, with its source and its unit, by the stage that reads it.

Model evaluations are counted in the units of `budget.Budget` (f~ and G~ at one point = 1);
normalized |det (5)| is det (5) over its largest value on the joint ranges (no unit); U are the
amplitudes of the auxiliary input u of (8) (m/s^2 or rad/s^2 per active coordinate).
"""

from __future__ import annotations

import numpy as np

# ------------------------------------------------------------------ model.py: what an evaluation costs

#: What an evaluation costs in `budget.Budget`: f~ and G~ at one point (`at`, the integration of (9))
#: is the unit, det (5) at one point a fifth of it (`at` takes both); a call over P points at
#: once 5 + P / 200 (measured: 33-70 us a point at a time, 0.2 ms + 0.15-0.5 us a point on
#: arrays, robots of 3 joints).
AT, DET_AT, CALL, POINT = 1.0, 0.2, 5.0, 1 / 200

# ------------------------------------------ cycle.py: the cycles and the integration of (9) along them

#: The eight pieces of one cycle: (start, end) in units of delta, signs of (u1, u2).
CYCLE_PIECES = (
    (0.0, 0.5, (1, 0)),
    (0.5, 1.0, (-1, 0)),
    (1.0, 1.5, (0, 1)),
    (1.5, 2.0, (0, -1)),
    (2.0, 2.5, (-1, 0)),
    (2.5, 3.0, (1, 0)),
    (3.0, 3.5, (0, -1)),
    (3.5, 4.0, (0, 1)),
)

#: DOP853's tolerances along a piece of a cycle or a coast (relative; absolute, in the state's SI
#: units), where the quadratures do not apply (the general form) or did not converge: the plan's
#: own tolerance PLAN_TOL is 1e-11.
CYCLE_RTOL, CYCLE_ATOL = 1e-12, 1e-13

#: The integration of (9) along a piece stops, as failed, where the normalized |det (5)| falls below
#: CYCLE_SINGULAR_STOP (f~ and G~ have poles there: the integrator would creep for minutes) or after
#: MAX_EVALUATIONS right-hand sides (a stiff stretch; DOP853 takes 12 per step).
CYCLE_SINGULAR_STOP, MAX_EVALUATIONS = 1e-4, 200_000

#: |q_b'| (rad/s or m/s) past which a failed integration is said to blow up: far above the q_b' a
#: plan lives with (a PRR's phase 1 near its singular set threw 51 m/s), far below where DOP853
#: stops a blow-up (1e13 on a 3R's phase 1).
BLOW_UP = 1e3

#: The cycle shapes the planners try: the paper's rectangle, and the skewed cycle (`cycle_pieces`).
SKEWS = (1.0, 0.5)

#: The least size `_agree` gives a value of q_b'' (m/s^2 or rad/s^2): near an equilibrium f~
#: cancels to nearly zero but keeps the rounding noise of its terms, of the size of gravity
#: (~1e-16 on a cycle that moves q3 of a vertical PPR by 1e-3 from its equilibrium, 1e-13 of the
#: integrand's own size), and each such piece was halved ten times for nothing.
LEAST_SIZE = 1.0

# -------------------------------------------------------------------- phase1.py: the bang-bang phase 1

#: Switching times of two coordinates closer than this (relative) are one: on a move where all
#: arrive at once (`straight_gains`) rounding leaves them 4e-15 s apart, and the sliver of a piece
#: between them was taken for the coast after phase 1 when the plan was refined.
SAME_TIME = 1e-13

# ---------------------- planner.py and its strategies (plan, route, solve, coasts, braking, elsewhere)

#: Tolerance on q_b and q_b' at the end of the plan (reduced model; m or rad, m/s or rad/s).
PLAN_TOL = 1e-11

#: Smallest normalized |det (5)| along phase 1 and along the cycles of a free-coast plan.
CLEARANCE = 1e-3

#: Least-squares shooting (the general form's cycles) one plan may spend before it gives up with
#: the reason, instead of trying every cycle count and start for minutes: model evaluations
#: (`budget.Budget`; 7,000 a second on this 2-core machine at its slowest, about three times as many
#: at its usual speed), so that the answer does not depend on the load.
SHOOTING_BUDGET = 100_000

#: Normalized |det (5)| below which phase 1 is also tried slower and around the singular set by
#: COMFORT: near it G~ (of order 1 / det) throws q_b' far, and every unit of q_b' is braked by
#: cycles that carry q_b away (a distance of order q_b'^2), to which it then coasts back (a PRR's
#: phase 1 that passed at 0.011 left q_b' = 51 m/s, braked in a maneuver of 1966 s).
COMFORT = 0.1

#: Fractions of the phase 1 gains tried there: the q_b' a rest-to-rest move throws grows with the
#: square root of its accelerations (the move's q_a' squared, times its duration).
SLOWER = (1.0, 0.25, 1 / 16)

#: Model evaluations of the shooting budget a search gets when a closed-form plan can be tried
#: after it (a twentieth of the whole).
BRIEF_SEARCH = 5_000

#: Of the first cycles (each run once or several times) twice this many are tried, the shortest
#: estimated maneuver first; for each, the smallest STOPS_PER_SPEED cycles of the grid that
#: bracket the stopping one.
COAST_CANDIDATES, STOPS_PER_SPEED = 24, 4

#: Bisection steps toward the singular set of (5) along a grid line of `cycle_effects` (1/64 of its
#: step), to the last cycle that keeps EDGE_CLEARANCE off it (nearer, the quadratures of a cycle
#: need ten halvings and more).
EDGE_STEPS, EDGE_CLEARANCE = 6, 0.005

#: The cycle times (fractions of the given one) of the general form's cycle-coast-cycle search: a
#: shorter cycle changes q_b less but depends on it less steeply (a 3R whose free link spins at
#: 1 rad/s: the last cycles' start a curve that folds on itself within 0.06 of U2 at 8 s).
SHORTER = (1.0, 0.5, 0.25)

#: Model evaluations `_stop_then_move`'s plans get together, after the coast's: a PPR task spent
#: 3.3 million (73 s) in them and planned nothing (bench_coverage, seed 11).
STOP_SEARCH = 30_000

#: Times `ends_many` halves every piece of the cycles whose batched quadratures did not converge.
HALVINGS = 4

#: The detour's grid of the active ranges (points per coordinate) and the normalized |det (5)| its
#: legs keep: well above CLEARANCE, so that the legs' bang-bang corners stay clear too.
DETOUR_POINTS, DETOUR_CLEARANCE = 121, 0.02

#: Model evaluations a search for a way across the singular set (`crossing_plan`) may take, its
#: plans included (`budget.Budget`, as SHOOTING_BUDGET).  Crossings of bench_coverage's tasks on
#: robots/ took 7,700-31,000 at the default seed, 86,000 and 96,000 at seed 3 (40,000 refused
#: them); a search that fails takes all of it (about 3 s), before the other partitions are tried.
CROSSING_BUDGET = 100_000

#: Points per active coordinate of the grid of configurations `elsewhere_plan` tries for q_a*, and
#: how many of them, the nearest to the goal's q_a first; the largest miss of q_b's goal (q_b and
#: q_b') its plan may predict (the cycles at q_a* and the move from there are solved apart).
ELSEWHERE_POINTS, ELSEWHERE_TRIES, ELSEWHERE_TOL = 9, 8, 1e-9

# ----------------------------------------------- meeting.py: the general form's cycle, coast and cycle

#: Runge-Kutta steps a second along the search's cycles (pieces of constant u: the steps meet
#: their ends) and along its coasts (q_a at rest: q_b moves smoothly).
CYCLE_STEPS, COAST_STEPS = 16, 4

#: The coast's length the search looks at (s); its orbits are first crossed with the curves
#: COARSE Runge-Kutta steps at a time.
COAST_HORIZON, COARSE = 64.0, 8

#: Amplitudes of the grid, as fractions of U_max: A's U1 and U2 and B's U1 (both signs and 0);
#: B's U2 on BRAKE_POINTS points of [-U_max_2, U_max_2].
LEVELS, BRAKE_POINTS = (1.0, 0.5, 0.25, 0.125), 33

#: Orbits and curves end where |q_b'| exceeds SPEED_CAP times the largest a first cycle leaves:
#: the drift has blown them up (q1'' = a q1'^2 does in finite time), or no last cycle could stop them.
SPEED_CAP = 10.0

#: Crossings refined, the shortest estimated maneuver first, before the search gives up; each is
#: first found again SHARPEN times on SHARP_POINTS cycles between the two of its curve segment.
REFINED, SHARPEN, SHARP_POINTS = 6, 1, 33

#: Newton steps of a crossing's refinement, and the integrations of its cycle it may take (one
#: from an 8 s cycle where q_b spins takes 75 ms).
NEWTON_STEPS, REFINE_EVALUATIONS = 8, 12

#: A crossing whose residual (q_b's miss, and q_b' at the end) on the accurate integration is
#: above FAR is not refined: the search's rough steps were far off there (q_b spins).  On the
#: 3R's 40 tasks of bench_coverage, none of the 40 refinements from above 1 converged; all 42
#: that converged started below 0.55.
FAR = 1.0

# ------------------------------------------- crossing.py: across a singular set with another partition

#: How far past the singular set of (5) a crossing stretch aims (normalized |det (5)| of the plan's
#: partition on the far side, tried in turn), and how far before it the stretch starts.
CROSSING_DEPTHS, CROSSING_BACKOFF = (0.05, 0.1, 0.2), 0.05

#: Fractions of the phase 1 gains the approach to CROSSING_BACKOFF is tried at (`gentlest`).
APPROACH_GAINS = SLOWER

#: Right-hand sides of (9) one crossing stretch may take (a stretch that needs more is thrown
#: near its own singular set: the next one is tried).
CROSSING_EVALUATIONS = 5_000

# --------------------------------------------------------- switching.py: changing partition on the way

#: Smallest normalized |det (5)| a partition must keep along its stretch of the way: well above
#: CLEARANCE, so that the passive coordinate of a stretch is not thrown far by a nearly singular
#: feedback; the smaller ones only where the stretches cannot cover the way keeping the first (a
#: 3R's three singular sets come within 0.2 of one another on many a straight way).
LEG_CLEARANCES = (0.2, 0.1, 0.05)

#: Changes of partition on the way `switching_plan` makes at most (a 3R whose three partitions are
#: general needs up to four on bench_coverage's tasks).
MAX_LEGS = 6

#: What a sample of the way under a ``brief`` partition costs `_brief_legs`, in changes of
#: partition: twenty samples (a twentieth of the way) are worth one change.
BRIEF_COST = 0.05

# --------------------------------------------------------------------- gravity.py: goals under gravity

#: Largest |f~(q_d, 0)| at an equilibrium goal, relative to `drift_scale` (at least 1, in m/s^2 or
#: rad/s^2): rounding of f~'s terms, of the size of gravity, leaves ~1e-15.
EQUILIBRIUM_TOL = 1e-9

#: Points per coordinate of the grid of the joint ranges `drift_scale` takes f~(q, 0) on, and the
#: normalized |det (5)| those points keep (near the singular set f~ has poles).
SCALE_POINTS, SCALE_CLEARANCE = 9, 0.1

#: The values of U2 (fractions of its bound) of the cycles `gravity_plan` tries: the default 17,
#: and +-2^-k down to 2^-30 (the sloped PPR's move of q1 by 0.0013 took cycles of |U2| = 7.6e-6).
FINE_LEVELS = tuple(sorted({*np.linspace(-1.0, 1.0, 17), *(s * 2.0**-k for k in range(4, 31) for s in (1, -1))}))

# ---------------------------------------------- shares.py: the automatic choice's shares of the search

#: Model evaluations (`budget.Budget`) the search of the automatic choice may spend in all: about
#: 50 s at this 2-core machine's usual speed, 140 s at its slowest (the sloped PPR's failed search
#: of all its steps took 1.35 million).
CHOICE_BUDGET = 1_000_000

#: A step's weight by form; times GRAVITY for a general form whose drift moves q_b at rest (its
#: cycles fight gravity: the sloped PPR's), times its clearance (below).
FORM_WEIGHT, GRAVITY = {"caplygin": 4.0, "triangular": 2.0, "general": 1.0}, 0.25

#: The clearance of a candidate: the smaller normalized |det (5)| at the start and the goal,
#: over CLEAR (at most 1), at least LEAST of the weight.
CLEAR, LEAST = 0.1, 0.1

#: The weights of the changes of partition on the way, among the triangular and Caplygin
#: partitions and among every partition.
SWITCH_WEIGHT = {"switching": 2.0, "every partition": 1.0}

# ----------------------------------------------- simulation.py: the verification on the full model (3)

#: DOP853's tolerances.  At 1e-12 the integration's own error reached 2e-9 at the end of a PRR
#: maneuver of 38 s whose plan misses by 2.5e-10 (the same at 1e-13 and 5e-14): more than the
#: 1e-9 that the verification is there to certify, and it made eectl plan such tasks again.
VERIFY_RTOL, VERIFY_ATOL = 1e-13, 1e-13

#: The simulation stops, as failed, where the normalized |det (5)| of the segment's partition falls
#: below this or changes sign: F of (7) has a pole there, and the integrator would creep for minutes.
#: Plans keep 1e-3 (CLEARANCE); the reduced model's integration stops at 1e-4.
VERIFY_SINGULAR_STOP = 1e-5

#: Longest step of the classical Runge-Kutta method inside an interval of a sampled controller:
#: with F held the motion is smooth there, and the local error O(h^5) at 5 ms is below 1e-10
#: for the robots' time scales of 0.1 s and more (tests/test_plant.py compares with DOP853).
HOLD_STEP = 0.005

# --------------------------------------------------------- replan.py: re-planning from measured states

#: Default largest |q_i - q_d,i| and |q_i'| (SI units) at which re-planning stops.
REPLAN_TOLERANCE = 1e-4

#: Default largest number of cycles run while re-planning.
REPLAN_MAX_CYCLES = 20

# ------------------------- choice.py, request.py and run.py: the search, the options, the verification

#: Largest distance of the full model's end state from the goal, |(q - q_d, q')| (SI units), for a
#: plan to count as a success: steer.json's final_error is certified below it.
GOAL_TOL = 1e-6

#: Full-model miss (as GOAL_TOL) above which the plan is planned again from the full model's state
#: (`run._refined`): the PPRs' plans end within it (bench_coverage).
REFINE_TOL = 1e-9

#: Smallest normalized |det (5)| accepted at the start and at the goal: below it the feedback (7)
#: is numerically undefined (F of order 1 / det).
SINGULAR_TOL = 1e-6

#: The forms in the order eectl prefers them when it chooses the partition (Sect. 3): a Caplygin
#: form's cycles are solved in closed form (Sect. 6), a triangular form's q_b by quadratures, the
#: general form's by integrating (9).
FORM_PREFERENCE = {"caplygin": 0, "triangular": 1, "general": 2}

#: Accepted (smallest, largest) size of each option (SI units): positions and velocities, the
#: bounds on u; the cycle time and the sampling step as `eectl.options.REALS` has them.
OPTION_LIMITS = {
    "start": (0, 1e3),
    "start_velocity": (0, 1e3),
    "goal": (0, 1e3),
    "max_accel": (1e-6, 1e3),
    "phase1_gain": (1e-6, 1e3),
}

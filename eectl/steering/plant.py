"""The robot a plan runs on, apart from the model it was planned on (issue 15, part 1).

The controller computes F by (7) with the model's dynamics from what it measures; the motion
follows the plant's full dynamics (3), B_p(q) q'' + h_p(q, q') = J_p(q)^T F.  A plant is a
second robot file with the same coordinates: a real robot's masses, inertias and lengths are
known to a few percent, and ``eectl steer --plant`` shows what that does to the plan.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eectl.errors import OptionError
from eectl.model.dynamics import derive
from eectl.model.numeric import full_model
from eectl.model.robot import Robot, load_robot
from eectl.options import bounded
from eectl.steering.constants import REPLAN_MAX_CYCLES, REPLAN_TOLERANCE


@dataclass(frozen=True)
class Execution:
    """How the plan is run after its verification: on which plant, measured how.

    ``noise``: standard deviation of the Gaussian noise added to every measured q_i and q_i'
    (SI units), seeded by ``seed``; ``hold``: F is computed at the samples t = k dt (and at the
    plan's switching instants) and held in between.  Noise implies ``hold``: a measurement
    happens at a sample.  ``replan``: after phase 1 and each cycle, plan the rest from the
    measured state (`eectl.steering.replan`) until within ``tolerance`` or ``max_cycles`` cycles.
    """

    plant: Robot | None
    noise: float = 0.0
    seed: int = 0
    hold: bool = False
    replan: bool = False
    tolerance: float = REPLAN_TOLERANCE
    max_cycles: int = REPLAN_MAX_CYCLES

    def __post_init__(self):
        for name in ("noise", "seed", "tolerance", "max_cycles"):  # as `eectl.options.execution` checks them
            object.__setattr__(self, name, bounded(name, getattr(self, name)))

    @property
    def sampled(self) -> bool:
        return self.hold or self.noise > 0

    def document(self) -> dict:
        """The ``execution`` entry of steer.json, before its results (no path: the name and hash)."""
        plant = self.plant
        doc = {
            "plant": None if plant is None else {"robot": plant.name, "content_hash": plant.content_hash},
            "noise": self.noise,
            "seed": self.seed,
            "sampled": self.sampled,
        }
        return (
            doc if not self.replan else {**doc, "replan": {"tolerance": self.tolerance, "max_cycles": self.max_cycles}}
        )


@dataclass(frozen=True)
class Plant:
    """The full dynamics (3) of the robot that moves, as a numpy function of the state and F.

    ``extra``: trailing arguments of the compiled B, h, J (the factors of one plant of
    `eectl.studies.robustness.Family`)."""

    _full: object
    extra: tuple[float, ...] = ()

    @classmethod
    def of(cls, robot: Robot, model: Robot) -> Plant:
        """The plant ``robot`` for the model ``model``: same coordinates and inputs, else
        bad input naming --plant."""
        check_plant(robot, model)
        return cls(full_model(derive(robot)))

    def accelerations(self, q, dq, F) -> np.ndarray:
        """q'' of (3) under the inputs F (the end-effector force of the paper)."""
        B, h, J = self._full.at(*q, *dq, *self.extra)
        return np.linalg.solve(B, J.T @ np.asarray(F, float) - h.reshape(-1))


def load_plant(path, model: Robot) -> Robot:
    """The plant file ``path``, read and validated as a robot file, and checked against ``model``
    (`check_plant`): what is done before anything is computed."""
    plant = load_robot(path)
    check_plant(plant, model)
    return plant


def check_plant(robot: Robot, model: Robot) -> None:
    """Refuse (naming plant) a plant whose coordinates, inputs or joint types are not
    the model's: checked before anything is computed."""
    if _shape(robot) != _shape(model):
        raise OptionError(
            "plant",
            f"{robot.path}: {_describe(robot)} differs from the model's {_describe(model)}; a plant is the "
            "same robot with other parameters",
        )


def _shape(robot: Robot):
    """What a plant shares with its model: the coordinates, the inputs and the joint types of a chain."""
    joints = None if robot.joints is None else tuple(j.type for j in robot.joints)
    return robot.coordinates, robot.inputs, joints


def _describe(robot: Robot) -> str:
    coordinates, inputs, joints = _shape(robot)
    kind = "an explicit model" if joints is None else "joints " + "".join(t[0].upper() for t in joints)
    return f"({', '.join(coordinates)}, inputs {', '.join(inputs)}, {kind})"

"""eectl's dynamics against an independent peer: pinocchio (PyPI package ``pin``, a test extra).

The chain of a robot file is built programmatically in pinocchio, joint by joint, from the
kinematics of robot-format.md: revolute joints about z, prismatic joints along the x axis of a
frame turned by ``axis``, links along their x axis, gravity along -y in a vertical plane.  Then,
at random states of random chains (n = 3..6, both joint types, measured-looking floats, axis and
centre-of-mass offsets, both planes), pinocchio's CRBA must give eectl's B(q), its RNEA with zero
acceleration eectl's c(q, q') + e(q), and its frame kinematics eectl's end-effector position p(q)
and Jacobian J(q).
"""

from __future__ import annotations

import numpy as np
import pytest
from chains import random_chain

from eectl.model.dynamics import derive
from eectl.model.numeric import lambdify
from eectl.model.robot import load_robot

pin = pytest.importorskip("pinocchio", reason="pinocchio is a test extra: pip install -e '.[test]'")

TOL = 1e-9  # relative to the largest entry: both sides are double-precision evaluations


def pinocchio_chain(joints, base, gravity):
    """A pinocchio model of the chain and the frame id of its end effector."""
    model = pin.Model()
    parent, previous = 0, None  # previous: (type, axis, length) of the link before
    rz = lambda angle: pin.utils.rotate("z", angle)  # noqa: E731
    for i, (kind, axis, mass, length, com, inertia) in enumerate(joints):
        if previous is None:
            placement = pin.SE3(rz(axis), np.array([base[0], base[1], 0.0]))
        else:
            kind0, axis0, length0 = previous
            # from joint i-1's frame to link i-1's frame (a prismatic joint keeps the orientation),
            # along link i-1 to joint i, then turned by this joint's axis
            undo = rz(-axis0) if kind0 == "prismatic" else np.eye(3)
            placement = (
                pin.SE3(undo, np.zeros(3))
                * pin.SE3(np.eye(3), np.array([length0, 0, 0]))
                * pin.SE3(rz(axis), np.zeros(3))
            )
        joint_model = pin.JointModelRZ() if kind == "revolute" else pin.JointModelPX()
        parent = model.addJoint(parent, joint_model, placement, f"q{i + 1}")
        link = pin.SE3(rz(-axis) if kind == "prismatic" else np.eye(3), np.zeros(3))
        body = pin.Inertia(mass, np.array([com, 0.0, 0.0]), np.diag([1e-3, 1e-3, inertia]))
        model.appendBodyToJoint(parent, link.act(body), pin.SE3.Identity())
        previous = (kind, axis, length)
    kind, axis, length = previous
    tip = pin.SE3(rz(-axis) if kind == "prismatic" else np.eye(3), np.zeros(3)) * pin.SE3(
        np.eye(3), np.array([length, 0, 0])
    )
    frame = model.addFrame(pin.Frame("tip", parent, 0, tip, pin.FrameType.OP_FRAME))
    model.gravity.linear = np.array(gravity)
    return model, frame


CASES = [
    (seed, n, plane)
    for seed, (n, plane) in enumerate(
        [(3, "horizontal"), (3, "vertical"), (4, "horizontal"), (4, "vertical"), (5, "vertical"), (6, "horizontal")]
    )
]


@pytest.mark.parametrize("seed, n, plane", CASES, ids=[f"n{n}-{plane}" for _, n, plane in CASES])
def test_eectl_agrees_with_pinocchio(tmp_path, seed, n, plane):
    rng = np.random.default_rng(1000 + seed)
    text, joints = random_chain(rng, n, plane)
    (tmp_path / "chain.toml").write_text(text)
    robot = load_robot(tmp_path / "chain.toml")
    dyn = derive(robot)
    base = [float(x) for x in robot.base]
    model, frame = pinocchio_chain(joints, base, [0, -9.81, 0] if plane == "vertical" else [0, 0, -9.81])
    data = model.createData()
    B, h, p, J = (lambdify([M], dyn.q + dyn.dq) for M in (dyn.B, dyn.c + dyn.e, dyn.p, dyn.J))
    for _ in range(10):
        q, v = rng.uniform(-2, 2, n), rng.uniform(-1.5, 1.5, n)
        args = (*q, *v)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T  # CRBA fills the upper triangle
        assert np.allclose(B(*args)[0], M, rtol=0, atol=TOL * np.abs(M).max())
        bias = pin.rnea(model, data, q, v, np.zeros(n))
        assert np.allclose(h(*args)[0][:, 0], bias, rtol=0, atol=TOL * max(1.0, np.abs(bias).max()))
        pin.framesForwardKinematics(model, data, q)
        assert np.allclose(p(*args)[0][:, 0], data.oMf[frame].translation[:2], rtol=0, atol=1e-12)
        Jp = pin.computeFrameJacobian(model, data, q, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        assert np.allclose(J(*args)[0], Jp[:2], rtol=0, atol=1e-12)

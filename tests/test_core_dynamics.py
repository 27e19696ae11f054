"""The engine's own world-frame dynamics pass against Pinocchio's algorithms.

For arms of one-degree-of-freedom joints the engine computes H, C q̇ + g, the
task frame's placement, 6-row Jacobian and classical acceleration at q̈ = 0 in
one kinematic pass of its own (chain.cpp; a planar chain, every joint revolute about parallel axes,
through 2-D recursions); any other arm goes
through Pinocchio's nonLinearEffects + crba.  Both are checked here against
Pinocchio's Python bindings (crba, nonLinearEffects, getFrameJacobian,
getFrameClassicalAcceleration), an independent implementation.
"""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest
from oracle import rel

import sliding_force as sf
from sliding_force import _core
from sliding_force.model.robot import RobotModel
from sliding_force.recipe import load_scenario_file
from sliding_force.task.scenario_file import shipped_scenario
from sliding_force.task.surfaces import Plane

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED



def pinocchio_terms(robot, q, v):
    """H, C q̇ + g, frame position and rotation, J (6 rows, LOCAL_WORLD_ALIGNED), classical acceleration at q̈ = 0."""
    model = robot.model
    data = model.createData()
    H = pin.crba(model, data, q)
    H = np.triu(H) + np.triu(H, 1).T
    nle = pin.nonLinearEffects(model, data, q, v)
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    fid = robot.frame_id
    J6 = pin.computeFrameJacobian(model, data, q, fid, LWA)
    acc = pin.getFrameClassicalAcceleration(model, data, fid, LWA).vector
    return H, nle, data.oMf[fid].translation.copy(), data.oMf[fid].rotation.copy(), J6, acc


def check(robot, surface, q, v):
    plant = _core.plant(robot, surface, 50.0)
    out = plant.check_dynamics(q, v)
    H, nle, pos, R, J6, acc = pinocchio_terms(robot, q, v)
    for name, want in (("H", H), ("nle", nle), ("position", pos), ("rotation", R), ("J6", J6), ("acc", acc)):
        engine, inner = out[name]
        assert rel(engine, want) < 1e-12, (name, engine, want)
        assert rel(inner, want) < 1e-12, (name, inner, want)
    return out["one_dof_joints"], out["planar"]


SHIPPED = ["ur5_table", "panda_table", "planar_incline"]


@pytest.mark.parametrize("name", ["paper"] + SHIPPED)
def test_world_frame_pass_equals_pinocchio_on_the_shipped_arms(name):
    sc = sf.paper_wall() if name == "paper" else load_scenario_file(shipped_scenario(name)).scenario
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = sc.q0 + 0.6 * rng.standard_normal(sc.robot.nq)
        v = 3.0 * rng.standard_normal(sc.robot.nv)
        one_dof, planar = check(sc.robot, sc.surface, q, v)
        assert one_dof, "the shipped arms have one-degree-of-freedom joints"
        assert planar == (name in ("paper", "planar_incline")), "the paper's arm and the incline's are planar chains"


def _chain(joints) -> pin.Model:
    """A chain of the given joint models with an off-axis body on each, and a tool frame."""
    model = pin.Model()
    parent = 0
    for k, joint in enumerate(joints):
        placement = pin.SE3(pin.rpy.rpyToMatrix(0.3 * k, -0.2, 0.5), np.array([0.05, 0.1 * k, 0.3]))
        parent = model.addJoint(parent, joint, placement, f"j{k}")
        inertia = pin.Inertia(1.0 + k, np.array([0.02, -0.01, 0.15]), np.diag([0.03, 0.035, 0.025 + 0.002 * k]))
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
    model.addFrame(pin.Frame("tool", parent, 0, pin.SE3(np.eye(3), np.array([0.0, 0.05, 0.2])), pin.FrameType.OP_FRAME))
    return model


def test_every_one_dof_joint_kind_takes_the_world_frame_pass():
    # Revolute about x/y/z and an unaligned axis, unbounded revolute, prismatic along an axis and
    # an unaligned one: the joint kinds the engine's own pass claims.
    joints = [pin.JointModelRX(), pin.JointModelRevoluteUnaligned(np.array([0.0, 0.6, 0.8])), pin.JointModelRUBZ(),
              pin.JointModelPY(), pin.JointModelPrismaticUnaligned(np.array([0.6, 0.0, 0.8])), pin.JointModelRZ()]
    robot = RobotModel(_chain(joints), "tool", "xyz")
    rng = np.random.default_rng(7)
    for _ in range(10):
        q = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))
        v = 2.0 * rng.standard_normal(robot.nv)
        assert check(robot, Plane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]), q, v) == (True, False)


def test_other_joints_go_through_pinocchios_algorithms():
    # A helical joint and a universal joint (two degrees of freedom) are not claimed by the engine's
    # own pass (sliding-force warns that it has not been tested with them).
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = RobotModel(_chain([pin.JointModelRZ(), pin.JointModelHZ(0.05), pin.JointModelRY()]), "tool", "xyz")
    rng = np.random.default_rng(8)
    q = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))
    v = rng.standard_normal(robot.nv)
    assert not check(robot, Plane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]), q, v)[0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        robot = RobotModel(_chain([pin.JointModelRZ(), pin.JointModelUniversal(np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))]),
                           "tool", "xyz")
    q = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))
    assert not check(robot, Plane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]), q, rng.standard_normal(robot.nv))[0]


# Exact quarter turns (rpy's cos(pi/2) is 6e-17, not 0): z to -y (about x) and z to -x (about y).
_X_UP_TO_MINUS_Y = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
_Z_TO_MINUS_X = np.array([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])


def _planar(base_rpy, tilt=0.0, tree=False) -> pin.Model:
    """Revolute joints about parallel axes: the base placement turned by ``base_rpy`` (or that rotation
    matrix), each next placement
    turned about the joint's z only (and one by pi about x, which flips its axis), offsets and centres of
    mass out of the plane, full body inertias; ``tilt`` [rad] turns one placement off the plane; ``tree``
    hangs a second branch on the first joint."""
    model = pin.Model()
    joints = [pin.JointModelRZ(), pin.JointModelRevoluteUnaligned(np.array([0.0, 0.0, -1.0])), pin.JointModelRUBZ(),
              pin.JointModelRZ()]
    base = np.asarray(base_rpy) if np.ndim(base_rpy) == 2 else pin.rpy.rpyToMatrix(*base_rpy)
    turns = [base, pin.rpy.rpyToMatrix(0, 0, 0.4), pin.rpy.rpyToMatrix(np.pi, 0, -0.7),
             pin.rpy.rpyToMatrix(tilt, 0, 1.1)]
    inertia = np.array([[0.03, 0.004, -0.002], [0.004, 0.035, 0.001], [-0.002, 0.001, 0.025]])
    parent, ids = 0, []
    for k, (joint, turn) in enumerate(zip(joints, turns)):
        placement = pin.SE3(turn, np.array([0.3, 0.05 * k, 0.02 * k]) if k else np.array([0.1, -0.2, 0.3]))
        parent = model.addJoint(parent, joint, placement, f"j{k}")
        ids.append(parent)
        model.appendBodyToJoint(parent, pin.Inertia(1.0 + k, np.array([0.15, 0.02, 0.05]), inertia), pin.SE3.Identity())
    if tree:  # a branch on the first joint, after the chain's joints (Pinocchio's order: parents first)
        b = model.addJoint(ids[0], pin.JointModelRZ(), pin.SE3(pin.rpy.rpyToMatrix(0, 0, -0.3), np.array([0.2, 0.1, 0.0])),
                           "branch")
        model.appendBodyToJoint(b, pin.Inertia(0.7, np.array([0.1, 0.0, 0.02]), inertia), pin.SE3.Identity())
    model.addFrame(pin.Frame("tool", ids[-1], 0, pin.SE3(pin.rpy.rpyToMatrix(0.2, 0.3, -0.1), np.array([0.0, 0.05, 0.2])),
                             pin.FrameType.OP_FRAME))
    return model


@pytest.mark.parametrize("base_rpy, tree", [((0.0, 0.0, 0.3), False), (_X_UP_TO_MINUS_Y, False),
                                            (_Z_TO_MINUS_X, False), ((0.3, -0.2, 0.5), False),
                                            ((0.3, -0.2, 0.5), True)])
def test_planar_chains_take_the_planar_pass(base_rpy, tree):
    # Parallel axes along the world's z, -y and -x (the plane's coordinates are the world's, permuted) or
    # turned off every world axis
    # (gravity then has components in the plane and out of it), an axis flipped, an unbounded joint, a
    # branch that carries no task frame.
    robot = RobotModel(_planar(base_rpy, tree=tree), "tool", "xyz")
    rng = np.random.default_rng(11)
    for _ in range(10):
        q = pin.randomConfiguration(robot.model, -np.pi * np.ones(robot.nq), np.pi * np.ones(robot.nq))
        v = 3.0 * rng.standard_normal(robot.nv)
        assert check(robot, Plane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]), q, v) == (True, True)


def test_an_axis_off_the_plane_takes_the_3d_pass():
    # One placement tilted by 1e-6 rad: the axes are no longer parallel (to 1e-14), so the 3-D pass runs,
    # and it still equals Pinocchio.
    robot = RobotModel(_planar((0.0, 0.0, 0.3), tilt=1e-6), "tool", "xyz")
    rng = np.random.default_rng(12)
    q = pin.randomConfiguration(robot.model, -np.pi * np.ones(robot.nq), np.pi * np.ones(robot.nq))
    assert check(robot, Plane([0.0, 0.0, 0.0], [0.0, 0.0, 1.0]), q, rng.standard_normal(robot.nv)) == (True, False)


def _kkt(robot, plane, q, v, tau, w):
    """The rigid plant at (q, v) under tau from Pinocchio's terms (pinocchio_terms) and a dense KKT solve:
    X, J, J̇q̇ (the task rows), d = n·X - n·p, J_φ = n^T J, γ = n·J̇q̇ + 2w J_φ q̇ + w² d, then
    H q̈ = τ - (C q̇ + g) + J_φ^T λ with J_φ q̈ = -γ."""
    H, nle, pos, _, J6, acc = pinocchio_terms(robot, q, v)
    rows = list(robot.axes)
    n_, p_ = np.asarray(plane.normal, float), np.asarray(plane.point, float)
    n_ = n_ / np.linalg.norm(n_)
    X, J, Jdq = pos[rows], J6[rows], acc[:3][rows]
    d = n_ @ X - n_ @ p_
    Jphi = (n_ @ J)[None, :]
    gamma = n_ @ Jdq + 2.0 * w * (Jphi @ v)[0] + w * w * d
    nv = robot.nv
    K = np.block([[H, -Jphi.T], [Jphi, np.zeros((1, 1))]])
    sol = np.linalg.solve(K, np.concatenate([tau - nle, [-gamma]]))
    return {"X": X, "J": J, "Jdot_qdot": Jdq, "Xdot": J @ v, "dist": np.array([d]), "Jphi": Jphi,
            "gamma": np.array([gamma]), "a": sol[:nv], "lam": sol[nv:]}


@pytest.mark.parametrize("base_rpy, tree, axes", [((0.0, 0.0, 0.3), False, "xyz"), (_X_UP_TO_MINUS_Y, False, "xz"),
                                                  (_Z_TO_MINUS_X, False, "zy"), ((0.0, 0.0, 0.3), True, "yx"),
                                                  ((0.0, 0.0, 0.3), False, "zx"), ((0.3, -0.2, 0.5), False, "xyz")])
def test_the_plants_pass_on_a_plane_equals_pinocchio(base_rpy, tree, axes):
    # The plant's own path on a plane (ArmData::plane_terms after dynamics_terms; a planar chain about a world
    # axis writes its task rows directly, ChainPass::task_terms): planar chains about z, -y and -x, a branch off
    # the frame's path, the task axes in any order and number, and a chain turned off every world axis (the
    # planar pass through the 6-row Jacobian), against Pinocchio's terms and a dense KKT solve.
    robot = RobotModel(_planar(base_rpy, tree=tree), "tool", axes)
    m = len(axes)
    plane = Plane(0.1 * np.arange(1.0, m + 1.0), np.array([0.3, -1.0, 0.6])[:m])
    plant = _core.plant(robot, plane, 30.0)
    rng = np.random.default_rng(13)
    for _ in range(10):
        q = pin.randomConfiguration(robot.model, -np.pi * np.ones(robot.nq), np.pi * np.ones(robot.nq))
        v, tau = 3.0 * rng.standard_normal(robot.nv), 5.0 * rng.standard_normal(robot.nv)
        out = plant.evaluate(q, v, tau)
        want = _kkt(robot, plane, q, v, tau, 30.0)
        for name, value in want.items():
            assert np.shape(out[name]) == np.shape(value), name
            assert rel(out[name], value) < 1e-12, (name, out[name], value)


def test_the_plants_pass_on_a_plane_equals_pinocchio_on_spatial_arms():
    # The same one-row kernels on arms that are not planar: six joints of every one-degree-of-freedom kind
    # (the engine's 3-D pass), and eight (above the fixed-size kernels: the general path).
    joints = [pin.JointModelRX(), pin.JointModelRevoluteUnaligned(np.array([0.0, 0.6, 0.8])), pin.JointModelRUBZ(),
              pin.JointModelPY(), pin.JointModelPrismaticUnaligned(np.array([0.6, 0.0, 0.8])), pin.JointModelRZ()]
    rng = np.random.default_rng(14)
    for chain in (joints, joints + [pin.JointModelRY(), pin.JointModelRX()]):
        robot = RobotModel(_chain(chain), "tool", "xyz")
        plane = Plane([0.1, 0.0, 0.2], [0.2, -0.4, 1.0])
        plant = _core.plant(robot, plane, 30.0)
        for _ in range(5):
            q = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))
            v, tau = 2.0 * rng.standard_normal(robot.nv), 5.0 * rng.standard_normal(robot.nv)
            out = plant.evaluate(q, v, tau)
            for name, value in _kkt(robot, plane, q, v, tau, 30.0).items():
                assert rel(out[name], value) < 1e-12, (len(chain), name, out[name], value)

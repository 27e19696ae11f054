"""Cross-check against MuJoCo: the same URDF in another physics library.

Along logged runs of the two orientation examples (and the position-only UR5
row), MuJoCo, given only the URDF (visuals, collisions and joint dynamics
stripped: kinematics and inertias only, no damping, no armature), must give

* the tool frame's forward kinematics: its position (``X`` of the log) and
  rotation (the logged tool axis and orientation error, and Pinocchio's ``R``);
* the contact force: ``λ`` recomputed from MuJoCo's mass matrix and bias forces
  (``mj_fullM``, ``qfrc_bias``) with the logged ``τ, q, q̇`` and the surface's
  constraint Jacobian and drift, by the KKT formula
  ``λ = (J_φ H⁻¹ J_φᵀ)⁻¹ (−γ − J_φ H⁻¹ (τ − b))``,
  ``γ = J_φX J̇q̇ + J̇_φX Ẋ + 2ω J_φ q̇ + ω² d``,
  equals the engine's ``λ`` (Pinocchio's constrained forward dynamics).

``J`` is MuJoCo's ``mj_jacBody`` and ``J̇q̇`` its central difference along
``q̇`` (step 1e-6 s); nothing of Pinocchio enters the recomputation.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from sliding_force.recipe import Recipe

mujoco = pytest.importorskip("mujoco", reason="the MuJoCo cross-check needs mujoco (the test extra installs it)")


def mujoco_model(robot):
    """MuJoCo's model of ``robot``'s URDF: kinematics and inertias only, locked joints fixed at 0."""
    tree = ET.parse(robot.urdf_path)
    root = tree.getroot()
    for parent in root.iter():
        for child in list(parent):
            if child.tag in ("visual", "collision", "dynamics", "transmission", "gazebo", "safety_controller",
                             "calibration", "mimic"):
                parent.remove(child)
    locked = set(robot.locked_joints)
    for joint in root.iter("joint"):
        if joint.get("name") in locked:
            joint.set("type", "fixed")  # the package locks these at q = 0 (the shipped scenarios' q_lock)
    ext = ET.SubElement(root, "mujoco")
    ET.SubElement(ext, "compiler", fusestatic="false", discardvisual="true", balanceinertia="false")
    model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    model.dof_armature[:] = 0.0
    model.dof_damping[:] = 0.0
    model.dof_frictionloss[:] = 0.0
    return model


@pytest.fixture(scope="module", params=["ur5_sphere_tool", "panda_table_tool", "ur5_sphere"])
def logged(request):
    recipe = Recipe.from_file(request.param).with_overrides({"sim.duration": 1.0, "sim.output_period": 0.01})
    built = recipe.build()
    result = recipe.run(built=built)
    assert result.ok
    assert "q_lock" not in recipe.scenario.robot  # locked joints at the neutral q = 0, as mujoco_model fixes them
    return request.param, recipe, built, result, mujoco_model(built.scenario.robot)


def full_mass_matrix(model, data, H):
    """``mj_fullM``: ``(m, d, dst)`` since MuJoCo 4, ``(m, dst, d.qM)`` before."""
    try:
        mujoco.mj_fullM(model, data, H)
    except TypeError:
        mujoco.mj_fullM(model, H, data.qM)


def _state(model, data, q, v):
    data.qpos[:] = q
    data.qvel[:] = v
    mujoco.mj_forward(model, data)


def test_mujoco_has_the_same_joints(logged):
    _, _, built, _, model = logged
    names = [model.joint(i).name for i in range(model.njnt)]
    assert names == list(built.scenario.robot.joint_names)
    assert model.nv == built.scenario.robot.nv and model.nq == built.scenario.robot.nq


def test_tool_frame_forward_kinematics_along_the_run(logged):
    name, recipe, built, result, model = logged
    robot = built.scenario.robot
    data = mujoco.MjData(model)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, robot.frame)
    assert body >= 0, f"MuJoCo has no body {robot.frame!r}"
    worst_p = worst_R = 0.0
    for i in range(0, len(result.t), 5):
        _state(model, data, result.q[i], result.v[i])
        R = data.xmat[body].reshape(3, 3)
        worst_p = max(worst_p, float(np.max(np.abs(data.xpos[body] - result.X[i]))))
        worst_R = max(worst_R, float(np.max(np.abs(R - robot.rotation(result.q[i])))))
        if result.tool_axis is not None:
            k = recipe.orientation.axis_index
            np.testing.assert_allclose(R[:, k], result.tool_axis[i], atol=1e-9)
            ctrl = built.controller
            target, _ = ctrl.orientation_target(float(result.t[i]))
            from sliding_force.analysis.orientation import orientation_error_angle

            assert abs(orientation_error_angle(R, target, k) - result.orientation_error[i]) < 1e-8
    print(f"{name}: max FK difference {worst_p:.1e} m, {worst_R:.1e} (rotation entries)")
    assert worst_p < 1e-12 and worst_R < 1e-12, (name, worst_p, worst_R)  # measured below 1e-15


def test_contact_force_from_mujocos_dynamics_equals_the_engines(logged):
    name, recipe, built, result, model = logged
    sc = built.scenario
    robot, surface = sc.robot, sc.surface
    w = recipe.sim.baumgarte
    data = mujoco.MjData(model)
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, robot.frame)
    n = model.nv
    jacp, jacr = np.zeros((3, n)), np.zeros((3, n))
    H = np.zeros((n, n))

    def jacobian(q):
        _state(model, data, q, np.zeros(n))
        mujoco.mj_jacBody(model, data, jacp, jacr, body)
        return jacp.copy()

    worst = 0.0
    h = 1e-6
    for i in range(0, len(result.t), 5):
        q, v, tau = result.q[i], result.v[i], result.tau[i]
        Jdq = (jacobian(q + h * v) - jacobian(q - h * v)) / (2 * h) @ v
        _state(model, data, q, v)
        mujoco.mj_jacBody(model, data, jacp, jacr, body)
        J = jacp.copy()
        full_mass_matrix(model, data, H)
        b = data.qfrc_bias.copy()
        X = data.xpos[body].copy()
        d, Jphi, drift = surface.constraint_terms(X, J @ v, J, Jdq)
        gamma = drift + 2.0 * w * (Jphi @ v) + w * w * d
        Hinv_Jt = np.linalg.solve(H, Jphi.T)
        lam = np.linalg.solve(Jphi @ Hinv_Jt, -gamma - Jphi @ np.linalg.solve(H, tau - b))
        worst = max(worst, float(np.max(np.abs(lam - result.lam[i]))))
    print(f"{name}: max |λ_MuJoCo − λ_engine| = {worst:.2e} N")
    assert worst < 1e-8, (name, worst)  # [N], λ ≈ 15-25 N; measured 2e-11 to 1.5e-10 N

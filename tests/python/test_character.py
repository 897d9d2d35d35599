"""The boxer and arena MJCF: layout, names, masses, stability at 120 Hz with two boxers in contact."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from aip import character, names


@pytest.fixture(scope="module")
def arena() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(character.arena_xml())


@pytest.fixture(scope="module")
def boxer() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(character.boxer_xml())


def test_assets_equal_generator_output():
    for filename, text in (("boxer.xml", character.boxer_xml()), ("arena.xml", character.arena_xml())):
        on_disk = (character.ASSET_DIR / filename).read_text()
        assert on_disk == text, f"{filename} is stale: run `python -m aip.character`"


def test_sizes(arena, boxer):
    assert (boxer.nq, boxer.nv, boxer.nu) == (names.NQ_BOXER, names.NV_BOXER, names.N_HINGES)
    assert (arena.nq, arena.nv, arena.nu) == (70, 68, 56)
    assert boxer.opt.timestep == pytest.approx(1 / 120)
    assert boxer.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert len(names.JOINTS) == 28 and len(set(names.JOINTS)) == 28
    assert 13 <= len(names.BODIES) <= 17


def test_names_match_model_order(boxer, arena):
    # Bodies: model order, root first (body 0 is the world).
    assert tuple(boxer.body(i).name for i in range(1, boxer.nbody)) == names.BODIES
    assert boxer.joint(0).type == mujoco.mjtJoint.mjJNT_FREE
    hinges = tuple(boxer.joint(i).name for i in range(1, boxer.njnt))
    assert hinges == names.JOINTS
    assert tuple(boxer.actuator(i).name for i in range(boxer.nu)) == names.ACTUATORS
    # Each hinge's qpos address follows the free joint in JOINTS order.
    for k, joint in enumerate(names.JOINTS):
        assert boxer.jnt_qposadr[boxer.joint(joint).id] == 7 + k
    # Arena: same names, prefixed, red block then blue block.
    for f, fighter in enumerate(names.FIGHTERS):
        root = arena.joint(names.prefixed(fighter, names.ROOT_JOINT))
        assert root.type == mujoco.mjtJoint.mjJNT_FREE and arena.jnt_qposadr[root.id] == 35 * f
        for k, joint in enumerate(names.JOINTS):
            jid = arena.joint(names.prefixed(fighter, joint)).id
            assert arena.jnt_qposadr[jid] == 35 * f + 7 + k
            assert arena.actuator(f * 28 + k).name == names.prefixed(fighter, joint)
        for body in (*names.BODIES, *names.KEY_BODIES, *names.TORSO_BODIES):
            arena.body(names.prefixed(fighter, body))  # raises KeyError when missing
        for geom in (*names.GLOVE_GEOMS, *names.FOOT_GEOMS):
            arena.geom(names.prefixed(fighter, geom))
    with pytest.raises(ValueError, match="valid: red, blue"):
        names.prefixed("green", "pelvis")


def test_mass_and_geoms(boxer):
    assert boxer.body_subtreemass[boxer.body("pelvis").id] == pytest.approx(70.0, abs=3.0)
    for foot in names.FOOT_GEOMS:
        assert int(boxer.geom(foot).type[0]) == mujoco.mjtGeom.mjGEOM_BOX
    for glove in names.GLOVE_GEOMS:
        assert int(boxer.geom(glove).type[0]) in (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_BOX)


def test_actuators_are_position_servos_over_joint_range(boxer):
    for k, joint in enumerate(names.JOINTS):
        jid = boxer.joint(joint).id
        np.testing.assert_allclose(boxer.actuator_ctrlrange[k], boxer.jnt_range[jid])
        assert boxer.actuator_trnid[k, 0] == jid
        kp = boxer.actuator_gainprm[k, 0]
        assert kp > 0 and boxer.actuator_biasprm[k, 1] == -kp  # position servo
        assert boxer.actuator_biasprm[k, 2] < 0  # kv damping


def test_stand_keyframe(arena):
    data = mujoco.MjData(arena)
    mujoco.mj_resetDataKeyframe(arena, data, arena.key(names.STAND_KEY).id)
    mujoco.mj_forward(arena, data)
    red = data.body(names.prefixed("red", "pelvis"))
    blue = data.body(names.prefixed("blue", "pelvis"))
    assert red.xpos[0] == pytest.approx(-0.9) and blue.xpos[0] == pytest.approx(0.9)
    # Facing each other: red's forward (+x of its pelvis) points at blue and vice versa.
    assert red.xmat.reshape(3, 3)[:, 0] @ np.array([1, 0, 0]) == pytest.approx(1.0)
    assert blue.xmat.reshape(3, 3)[:, 0] @ np.array([-1, 0, 0]) == pytest.approx(1.0)
    # Soles within 2 mm of the floor, nothing touching anything else.
    for fighter in names.FIGHTERS:
        for foot in names.FOOT_GEOMS:
            g = data.geom(names.prefixed(fighter, foot))
            sole = g.xpos[2] - arena.geom(g.id).size[2]
            assert 0.0 <= sole < 0.002
    assert data.ncon == 0, [(arena.geom(c.geom1).name, arena.geom(c.geom2).name) for c in data.contact]


def test_contact_filtering(arena):
    """Parent-child pairs never collide; the fighters collide with each other and the floor."""
    floor = arena.geom(names.FLOOR_GEOM).id
    red_glove = arena.geom(names.prefixed("red", "right_glove")).id
    blue_head = arena.geom(names.prefixed("blue", "head")).id
    for g in (red_glove, blue_head):
        assert arena.geom_contype[g] & arena.geom_conaffinity[floor]
    assert arena.geom_contype[red_glove] & arena.geom_conaffinity[blue_head]
    assert arena.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_FILTERPARENT == 0


def test_two_boxers_in_contact_are_stable_for_5_s(arena):
    """Boxers dropped 0.45 m apart (gloves and forearms interpenetrating the other's), servoing the
    guard pose for 5 s at 120 Hz: no NaN, no exploding velocity, contacts really happen."""
    data = mujoco.MjData(arena)
    key = arena.key(names.STAND_KEY)
    mujoco.mj_resetDataKeyframe(arena, data, key.id)
    data.qpos[0] = -0.22  # red root x
    data.qpos[35] = 0.22  # blue root x
    data.qpos[[2, 37]] += 0.05  # dropped from 5 cm
    data.ctrl[:] = key.ctrl
    red_bodies = {arena.body(names.prefixed("red", b)).id for b in names.BODIES}
    max_speed, fighter_contacts = 0.0, 0
    for _ in range(600):
        mujoco.mj_step(arena, data)
        assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
        max_speed = max(max_speed, float(np.abs(data.qvel).max()))
        for c in data.contact[: data.ncon]:
            b1, b2 = arena.geom_bodyid[c.geom1], arena.geom_bodyid[c.geom2]
            if b1 != 0 and b2 != 0 and ((b1 in red_bodies) != (b2 in red_bodies)):
                fighter_contacts += 1
    assert fighter_contacts > 0, "the boxers never touched: the test proves nothing"
    assert max_speed < 30.0, f"joint or root speed reached {max_speed:.1f} (rad|m)/s"
    # Servoing the guard on the floor keeps the boxers' roots at a sane height (no launch).
    assert 0.1 < data.qpos[2] < 1.5 and 0.1 < data.qpos[37] < 1.5

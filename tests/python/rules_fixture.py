"""Shared fixtures of the rules trainer and runtime both implement (docs/rules.md): recorded arena
states with the answers of the trainer's implementations (aip.strikes through ArenaEnv, ArenaEnv's
fall rule, aip.assist and aip.partner through ArenaEnv's gathering, the stand-keyframe reset),
replayed through the C++ core's by RulesParity.* (godot_plugin/tests/test_rules_parity.cpp, run
by tests/python/test_rules_parity.py).

    python tests/python/rules_fixture.py OUT_DIR

Files (plain text, numbers written with 17 significant digits):

  hits.txt    `aip-rules-hits 1 NSEQ NQ DT`; per sequence `seq NAME STEPS`, STEPS + 1 lines of
              arena qpos (the start, then the end of each policy step), then STEPS lines
              `hits K a g b ...` (attacker fighter index, glove geom id, struck body id per hit)
  falls.txt   `aip-rules-falls 1 N NQ`; per state `state NAME fallen_0 fallen_1 lowest_0 lowest_1`
              (lowest: the fighter's lowest fall-geom point) and a line of arena qpos
  shapes.xml  one free body per geom type (sphere, capsule, box, cylinder, ellipsoid)
  shapes.txt  `aip-rules-shapes 1 N NQ NGEOM`; per state a qpos line and a line of each geom's lowest point
  assist.txt  `aip-rules-assist 1 N NQ NV`; per case `case NAME FIGHTER STRENGTH tx ty tz`, qpos, qvel
  puppet.txt  `aip-rules-puppet 1 N NQ NV`; per case `case NAME FIGHTER fx fy fz tx ty tz`, arena
              qpos, arena qvel, target qpos (fighter layout), target qvel (fighter layout)
  reset.txt   `aip-rules-reset 1 NQ NV NU NBODY`; qpos, qvel, ctrl, xpos after
              ArenaEnv.reset_to_keyframe("stand")
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from aip import names, rules
from aip.config import load_config
from aip.demo_data import build_demo_data, synthetic_sets
from aip.env import STAGE, ArenaEnv, ArenaLayout, load_arena, lowest_point
from aip.motion import rotations as rot

RED, BLUE = 0, 1


def row(values) -> str:
    return " ".join(f"{float(v):.17g}" for v in np.ravel(values))


def make_env(*overrides: str) -> ArenaEnv:
    cfg = load_config(None, ["env.num_envs=1", *overrides])
    model, _ = load_arena(cfg)
    layout = ArenaLayout.from_model(model, names)
    single, pairs = synthetic_sets(0)
    return ArenaEnv(cfg, model, build_demo_data(model, layout, single, pairs, cfg.sim.policy_hz).pool, names)


class Scene:
    """One arena copy of the trainer's environment, posed by hand."""

    def __init__(self, env: ArenaEnv):
        self.env = env
        self.model = env.model
        self.ids = np.arange(1)
        self.stand = self.model.key_qpos[self.model.key(names.STAND_KEY).id].copy()

    def set(self, qpos: np.ndarray, qvel: np.ndarray | None = None) -> None:
        env = self.env
        env.qpos[0] = qpos
        env.qvel[0] = 0.0 if qvel is None else qvel
        env.batch.forward(self.ids, stage=STAGE)

    def qidx(self, f: int) -> np.ndarray:
        return self.env._qpos_idx[f]

    def joint(self, qpos: np.ndarray, f: int, values: dict[str, float]) -> np.ndarray:
        q = qpos.copy()
        for name, v in values.items():
            q[self.qidx(f)[7 + names.JOINTS.index(name)]] = v
        return q

    def geom(self, name: str) -> int:
        return self.model.geom(name).id

    def geom_pos(self, qpos: np.ndarray, g: int) -> np.ndarray:
        self.set(qpos)
        return self.env.geom_xpos[0, g].copy()

    def moved(self, qpos: np.ndarray, f: int, by) -> np.ndarray:
        q = qpos.copy()
        q[self.qidx(f)[0:3]] += by
        return q

    def glove_at(self, qpos: np.ndarray, f: int, glove: int, point) -> np.ndarray:
        """qpos with fighter f moved so that the centre of its glove geom is at point."""
        return self.moved(qpos, f, np.asarray(point) - self.geom_pos(qpos, glove))


# ---------------------------------------------------------------------------------------------
# Hits
# ---------------------------------------------------------------------------------------------


@dataclass
class Sequence:
    name: str
    states: list[np.ndarray]
    hits: list[list[tuple[int, int, int]]] = field(default_factory=list)


def replay_hits(scene: Scene, states: list[np.ndarray]) -> list[list[tuple[int, int, int]]]:
    """The trainer's hits (aip.strikes through ArenaEnv) at the end of each step of states."""
    env, ids = scene.env, scene.ids
    scene.set(states[0])
    env.touching[:] = False
    env._remember_poses(ids)
    out = []
    for q in states[1:]:
        scene.set(q)
        terms = env._strike_terms(ids)
        env.touching[ids] = terms.touching
        env._remember_poses(ids)
        found = []
        for f, g, b in zip(*np.nonzero(terms.hits[0])):
            found.append((int(f), int(env._glove_geoms[f][g]), int(env.target_body_ids(1 - f)[b])))
        out.append(sorted(found))
    return out


def approach(scene: Scene, start: np.ndarray, f: int, glove: int, target: int, outward, gaps) -> list[np.ndarray]:
    """States with fighter f's glove moved along the line `outward` (from the target geom's centre)
    at the given gaps between the two surfaces (metres; < 0: pressed in)."""
    m = scene.model
    centre = scene.geom_pos(start, target)
    n = np.asarray(outward, dtype=float) / np.linalg.norm(outward)
    reach = m.geom_size[glove, 0] + m.geom_size[target, 0]
    return [scene.glove_at(start, f, glove, centre + n * (reach + gap)) for gap in gaps]


def gaps_closing(first: float, speed: float, dt: float, steps: int) -> list[float]:
    return [first - speed * dt * k for k in range(steps)]


def hit_sequences(scene: Scene, dt: float) -> list[Sequence]:
    g = scene.geom
    punch = {"right_shoulder_y": -1.45, "right_shoulder_x": 0.0, "right_shoulder_z": 0.0, "right_elbow": 0.05}
    arms_down = {j: 0.0 for j in names.JOINTS if "shoulder" in j or "elbow" in j}
    red_punch = scene.joint(scene.stand, RED, punch)
    open_guard = scene.joint(red_punch, BLUE, arms_down)  # blue's head and torso open
    glove, head = g("red/right_glove"), g("blue/head")
    front = (-1.0, 0.0, 0.0)  # from blue's head toward red
    seqs = []

    def add(name, states):
        seqs.append(Sequence(name, states))

    # A touch at 2.2 m/s, the glove resting on the head for 3 steps (one hit), pulled back and
    # landed again at 3 m/s (a second hit).
    gaps = gaps_closing(0.16, 2.2, dt, 3) + [0.0133] * 3 + [0.10, 0.0]
    add("head_2.2_rest_again_3.0", approach(scene, open_guard, RED, glove, head, front, gaps))
    # Below the speed: nothing; a little above and a little below the threshold.
    add("head_1.9", approach(scene, open_guard, RED, glove, head, front, gaps_closing(0.12, 1.9, dt, 4)))
    add("head_just_above", approach(scene, open_guard, RED, glove, head, front,
                                    gaps_closing(0.12, rules.HIT_SPEED_M_S * 1.01, dt, 4)))  # fmt: skip
    add("head_just_below", approach(scene, open_guard, RED, glove, head, front,
                                    gaps_closing(0.12, rules.HIT_SPEED_M_S * 0.99, dt, 4)))  # fmt: skip
    # Grazing: the glove sweeps round the head at 3 m/s within touching distance, closing on it
    # at nothing (the glove's total speed is far above the threshold).
    centre = scene.geom_pos(open_guard, head)
    radius = scene.model.geom_size[glove, 0] + scene.model.geom_size[head, 0] - 0.005
    states = [scene.glove_at(open_guard, RED, glove, centre + (radius + 0.03) * np.array([-1.0, 0, 0]))]
    for k in range(1, 4):
        a = np.pi - 0.6 * k  # round the front of the head, 0.6 rad a step (about 3 m/s)
        states.append(scene.glove_at(open_guard, RED, glove, centre + radius * np.array([np.cos(a), np.sin(a), 0.0])))
    add("graze_3.0", states)
    # Touched slowly (0.6 m/s), then pushed in at 3 m/s: one touch, begun too slowly, no hit;
    # pulled back and landed fast: a hit.
    gaps = [0.035, 0.015, 0.015 - 0.1, 0.015 - 0.2, 0.12, 0.02]
    add("slow_then_push", approach(scene, open_guard, RED, glove, head, front, gaps))
    # A glove fast on a body that is no target: blue's thigh and blue's forearm in guard.
    thigh = g("blue/right_thigh")
    add("thigh_3.0", approach(scene, open_guard, RED, glove, thigh, front, gaps_closing(0.12, 3.0, dt, 4)))
    forearm = g("blue/right_lower_arm")
    add("forearm_3.0", approach(scene, red_punch, RED, glove, forearm, front, gaps_closing(0.12, 3.0, dt, 4)))
    # Where torso and chest meet: two geoms of one body, one hit.
    torso = g("blue/torso")
    m = scene.model
    top = scene.geom_pos(open_guard, torso) + (0.0, 0.0, m.geom_size[torso, 1] * 0.9)
    reach = m.geom_size[glove, 0] + m.geom_size[torso, 0]
    add("torso_and_chest", [scene.glove_at(open_guard, RED, glove, top + np.array([-1.0, 0, 0]) * (reach + gap))
                            for gap in gaps_closing(0.12, 3.0, dt, 4)])  # fmt: skip
    # Blue's glove on red's head, and both moving toward each other at 1.5 m/s each.
    blue_punch = scene.joint(scene.joint(scene.stand, BLUE, punch), RED, arms_down)
    add("blue_on_red_3.0", approach(scene, blue_punch, BLUE, g("blue/right_glove"), g("red/head"), (1.0, 0, 0),
                                    gaps_closing(0.12, 3.0, dt, 4)))  # fmt: skip
    start = approach(scene, open_guard, RED, glove, head, front, [0.12])[0]
    states = [scene.moved(scene.moved(start, RED, (0.05 * k, 0, 0)), BLUE, (-0.05 * k, 0, 0)) for k in range(4)]
    add("both_moving_1.5_each", states)
    for s in seqs:
        s.hits = replay_hits(scene, s.states)
    return seqs


# ---------------------------------------------------------------------------------------------
# Falls
# ---------------------------------------------------------------------------------------------


def fighter_lowest(scene: Scene, qpos: np.ndarray, f: int) -> float:
    scene.set(qpos)
    return float(scene.env.lowest_point(scene.env._fall_geoms[f])[0].min())


def at_height(scene: Scene, qpos: np.ndarray, f: int, lowest: float) -> np.ndarray:
    """qpos with fighter f moved up or down so that its lowest fall-geom point is at `lowest`."""
    q = scene.moved(qpos, f, (0.0, 0.0, lowest - fighter_lowest(scene, qpos, f)))
    # once more for the rounding of the first move
    return scene.moved(q, f, (0.0, 0.0, lowest - fighter_lowest(scene, q, f)))


def turned(scene: Scene, qpos: np.ndarray, f: int, quat: np.ndarray) -> np.ndarray:
    q = qpos.copy()
    i = scene.qidx(f)
    q[i[3:7]] = rot.normalize(rot.quat_mul(quat, q[i[3:7]]))
    return q


def fall_states(scene: Scene) -> list[tuple[str, np.ndarray]]:
    margin = rules.FALL_MARGIN_M
    rng = np.random.default_rng(5)
    on_back = rot.quat_from_axis_angle(np.array([0.0, 1.0, 0.0]), np.pi / 2)
    lying = at_height(scene, turned(scene, scene.stand, RED, on_back), RED, -0.004)
    out = [("stand", scene.stand), ("lying", lying)]
    # A body bouncing on the canvas: down, up by 3 cm, down again (each state on its own).
    out += [("bounce_up", scene.moved(lying, RED, (0, 0, 0.034))), ("bounce_down", scene.moved(lying, RED, (0, 0, 0.002)))]
    # Random poses with the lowest point just above and just below the margin.
    for k in range(6):
        q = scene.stand.copy()
        f = k % 2
        i = scene.qidx(f)
        q[i[7:]] += rng.normal(0, 0.4, len(i) - 7)
        axis = rng.normal(size=3)
        axis[2] = 0
        q = turned(scene, q, f, rot.quat_from_axis_angle(axis, rng.uniform(0.3, 1.5)))
        out.append((f"pose{k}_above", at_height(scene, q, f, margin + 1e-7)))
        out.append((f"pose{k}_below", at_height(scene, q, f, margin - 1e-7)))
    return out


SHAPES_XML = """
<mujoco model="shapes">
  <worldbody>
    <body name="sphere" pos="0 0 1"><freejoint/><geom type="sphere" size="0.1"/></body>
    <body name="capsule" pos="1 0 1"><freejoint/><geom type="capsule" size="0.05 0.2"/></body>
    <body name="box" pos="2 0 1"><freejoint/><geom type="box" size="0.1 0.2 0.3"/></body>
    <body name="cylinder" pos="3 0 1"><freejoint/><geom type="cylinder" size="0.08 0.25"/></body>
    <body name="ellipsoid" pos="4 0 1"><freejoint/><geom type="ellipsoid" size="0.1 0.15 0.3"/></body>
  </worldbody>
</mujoco>
"""


def shape_states(model: mujoco.MjModel, count: int = 8) -> list[tuple[np.ndarray, np.ndarray]]:
    """Random orientations of every shape; each state's qpos and the lowest point of each geom."""
    data = mujoco.MjData(model)
    rng = np.random.default_rng(11)
    out = []
    for _ in range(count):
        for b in range(model.nbody - 1):
            a = model.jnt_qposadr[b]
            data.qpos[a:a + 3] = (b, 0.0, rng.uniform(0.2, 1.0))
            data.qpos[a + 3:a + 7] = rot.normalize(rng.normal(size=4))
        if not out:  # the first state upright, axes along the world's
            for b in range(model.nbody - 1):
                data.qpos[model.jnt_qposadr[b] + 3:model.jnt_qposadr[b] + 7] = (1, 0, 0, 0)
        mujoco.mj_kinematics(model, data)
        low = lowest_point(data.geom_xpos[None, :, 2], data.geom_xmat[None], model.geom_size,
                           model.geom_type, model.geom_rbound)[0]  # fmt: skip
        out.append((data.qpos.copy(), low))
    return out


# ---------------------------------------------------------------------------------------------
# Balance assist and the physical puppet drive
# ---------------------------------------------------------------------------------------------


def lean_ratio(scene: Scene, qpos: np.ndarray, f: int) -> tuple[float, np.ndarray]:
    """off / height of fighter f's lean, as aip.assist measures it, and the lean's direction."""
    env = scene.env
    scene.set(qpos)
    com = env.subtree_com[0, env._body_idx[f, 0]]
    feet = env.xpos[0, env._foot_idx[f]].mean(0)
    d = com[0:2] - feet[0:2]
    return float(np.linalg.norm(d) / max(rules.ASSIST_MIN_HEIGHT_M, com[2] - feet[2])), d


def leaning(scene: Scene, qpos: np.ndarray, f: int, axis, ratio: float) -> np.ndarray:
    """qpos with fighter f's root turned about the horizontal `axis` until off / height = ratio."""
    axis = np.asarray(axis, dtype=float)

    def tilt(a):
        return turned(scene, qpos, f, rot.quat_from_axis_angle(axis, a))

    lo, hi = 0.0, 0.6
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if lean_ratio(scene, tilt(mid), f)[0] < ratio else (lo, mid)
    return tilt(0.5 * (lo + hi))


@dataclass
class Case:
    name: str
    fighter: int
    qpos: np.ndarray
    qvel: np.ndarray
    numbers: tuple[float, ...] = ()
    extra: tuple[np.ndarray, ...] = ()


def assist_cases(scene: Scene) -> list[Case]:
    env = scene.env
    free = np.tan(np.radians(rules.ASSIST_FREE_LEAN_DEG))
    zero = np.zeros(scene.model.nv)
    cases = []
    for f in (RED, BLUE):
        side = (1.0, 0.0, 0.0) if f == RED else (0.3, 1.0, 0.0)
        poses = {
            "upright": scene.stand,
            "free_lean_within": leaning(scene, scene.stand, f, side, free * (1 - 1e-6)),
            "free_lean_beyond": leaning(scene, scene.stand, f, side, free * (1 + 1e-6)),
            "lean_15deg": leaning(scene, scene.stand, f, side, np.tan(np.radians(15))),
        }
        # lying past flat: the centre of mass below the feet, its height taken as ASSIST_MIN_HEIGHT_M
        lying = turned(scene, scene.stand, f, rot.quat_from_axis_angle(np.array([0.0, 1.0, 0.0]), 1.62))
        poses["lying_low_com"] = at_height(scene, lying, f, 0.0)
        for name, q in poses.items():
            for strength in (0.0, 0.3, 1.0):
                _, d = lean_ratio(scene, q, f)
                tip_axis = np.array([-d[1], d[0], 0.0]) / max(np.linalg.norm(d), 1e-12)
                quat = q[scene.qidx(f)[3:7]]
                for how, w_world in (("still", np.zeros(3)), ("tipping", 1.5 * tip_axis), ("recovering", -1.5 * tip_axis)):
                    v = zero.copy()
                    v[env._qvel_idx[f][3:6]] = rot.quat_rotate(rot.quat_conj(quat), w_world)
                    scene.set(q, v)
                    torque = env.assist_torque(scene.ids, f, strength)[0]
                    cases.append(Case(f"{name}_{how}_s{strength}", f, q, v, (strength, *torque)))
    return cases


def puppet_cases(scene: Scene) -> list[Case]:
    env = scene.env
    rng = np.random.default_rng(13)
    nq, nv = env._qpos_idx.shape[1], env._qvel_idx.shape[1]
    cases = []
    for f in (RED, BLUE):
        me = scene.stand[scene.qidx(f)]
        turns = {"near": (0.01, -0.006, 0.004, 0.05), "far": (1.2, 0.4, 0.0, 0.3), "turned_170": (0.0, 0.0, 0.0, np.radians(170)),
                 "turned_190": (0.0, 0.0, 0.0, np.radians(190))}  # fmt: skip
        for name, (dx, dy, dz, angle) in turns.items():
            for moving in (False, True):
                target = me.copy()
                target[0:3] += (dx, dy, dz)
                axis = (0.0, 0.0, 1.0) if name.startswith("turned") else rng.normal(size=3)
                target[3:7] = rot.normalize(rot.quat_mul(rot.quat_from_axis_angle(np.asarray(axis), angle), target[3:7]))
                target_v = np.zeros(nv)
                v = np.zeros(scene.model.nv)
                if moving:
                    target_v[0:6] = rng.normal(0, 0.8, 6)
                    v[env._qvel_idx[f]] = rng.normal(0, 0.5, nv)
                scene.set(scene.stand, v)
                force, torque = env.partner_wrench(scene.ids, f, target[None], target_v[None])
                cases.append(Case(f"{name}_{'moving' if moving else 'still'}", f, scene.stand.copy(), v,
                                  (*force[0], *torque[0]), (target, target_v)))  # fmt: skip
    assert all(len(c.extra[0]) == nq for c in cases)
    return cases


# ---------------------------------------------------------------------------------------------
# Writing
# ---------------------------------------------------------------------------------------------


def write_rules_fixtures(out: Path) -> dict:
    """Every fixture file into out; returns what the Python test checks about them."""
    out.mkdir(parents=True, exist_ok=True)
    env = make_env()
    scene = Scene(env)
    m = scene.model
    dt = env.cfg.derived.policy_dt_s

    seqs = hit_sequences(scene, dt)
    lines = [f"aip-rules-hits 1 {len(seqs)} {m.nq} {dt:.17g}"]
    for s in seqs:
        lines.append(f"seq {s.name} {len(s.states) - 1}")
        lines += [row(q) for q in s.states]
        lines += [f"hits {len(h)}" + "".join(f" {a} {g} {b}" for a, g, b in h) for h in s.hits]
    (out / "hits.txt").write_text("\n".join(lines) + "\n")

    falls = fall_states(scene)
    lines = [f"aip-rules-falls 1 {len(falls)} {m.nq}"]
    fallen = {}
    for name, q in falls:
        scene.set(q)
        down = env.fallen(scene.ids)[0]
        low = [fighter_lowest(scene, q, f) for f in (RED, BLUE)]
        fallen[name] = down.tolist()
        lines.append(f"state {name} {int(down[0])} {int(down[1])} {low[0]:.17g} {low[1]:.17g}")
        lines.append(row(q))
    (out / "falls.txt").write_text("\n".join(lines) + "\n")

    (out / "shapes.xml").write_text(SHAPES_XML)
    shapes = mujoco.MjModel.from_xml_string(SHAPES_XML)
    states = shape_states(shapes)
    lines = [f"aip-rules-shapes 1 {len(states)} {shapes.nq} {shapes.ngeom}"]
    for q, low in states:
        lines += [row(q), row(low)]
    (out / "shapes.txt").write_text("\n".join(lines) + "\n")

    assist = assist_cases(scene)
    lines = [f"aip-rules-assist 1 {len(assist)} {m.nq} {m.nv}"]
    for c in assist:
        lines += [f"case {c.name} {c.fighter} {row(c.numbers)}", row(c.qpos), row(c.qvel)]
    (out / "assist.txt").write_text("\n".join(lines) + "\n")

    puppet = puppet_cases(scene)
    lines = [f"aip-rules-puppet 1 {len(puppet)} {m.nq} {m.nv}"]
    for c in puppet:
        lines += [f"case {c.name} {c.fighter} {row(c.numbers)}", row(c.qpos), row(c.qvel), row(c.extra[0]), row(c.extra[1])]
    (out / "puppet.txt").write_text("\n".join(lines) + "\n")

    env.reset_to_keyframe(names.STAND_KEY, 0.0)
    lines = [f"aip-rules-reset 1 {m.nq} {m.nv} {m.nu} {m.nbody}",
             row(env.qpos[0]), row(env.qvel[0]), row(env.ctrl[0]), row(env.xpos[0])]  # fmt: skip
    (out / "reset.txt").write_text("\n".join(lines) + "\n")
    return {"hits": {s.name: s.hits for s in seqs}, "fallen": fallen, "assist": assist, "puppet": puppet}


if __name__ == "__main__":
    write_rules_fixtures(Path(sys.argv[1]))

"""A bout in the trainer's environment with exported policies, to hold the runtime to it.

From the arena's stand keyframe at rest, both fighters on their ONNX models (ONNX Runtime, one
thread, as the runtime runs them), `aip.env.ArenaEnv` plays the bout with the training's substeps
and the runtime's settings (no partner, no help): every body position after each policy step, and
the hits (aip.strikes' rule) and falls of each step. The runtime plays the same bout in headless
Godot (tests/godot/closed_loop.gd: an AIPArena and two AIPFighter on the same models, game ticks
of 2 physics steps); `compare` gives the largest body deviation up to given times and the first
event (hit, fall) that differs. tests/python/test_closed_loop.py holds the 2 s deviation to 1e-3 m;
`make bench` prints the figures (tools/godot_bench.py).

File written by the Godot side (and by `write_bout` for this side):
    aip-bout 1 STEPS NBODY
    step K                        then a line of NBODY x 3 body positions (MuJoCo frame)
    hit K ATTACKER BODY           a hit in step K (struck body's name)
    fall K FIGHTER                fighter's first fall, in step K
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import onnxruntime as ort

from aip import names

INPUTS = ("self_qpos", "self_qvel", "self_xpos", "opp_qpos", "opp_qvel", "opp_xpos")


@dataclass
class Bout:
    xpos: list[np.ndarray] = field(default_factory=list)  # per policy step: (nbody, 3)
    events: list[tuple[int, str, str, str]] = field(default_factory=list)  # (step, "hit"/"fall", fighter, body)

    def first_fall(self) -> int | None:
        steps = [e[0] for e in self.events if e[1] == "fall"]
        return min(steps) if steps else None


def session(path: Path) -> ort.InferenceSession:
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = 1
    opts.inter_op_num_threads = 1
    return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])


def trainer_bout(policy_dir: Path, seconds: float) -> Bout:
    """The bout in ArenaEnv (one copy), until `seconds` or the first fall (the episode's end)."""
    from aip.config import load_config
    from aip.demo_data import build_demo_data, synthetic_sets
    from aip.env import ArenaEnv, ArenaLayout, load_arena

    cfg = load_config(None, ["env.num_envs=1", "sim.num_threads=1", f"env.episode_s={seconds + 1.0}"])
    model, _ = load_arena(cfg)
    layout = ArenaLayout.from_model(model, names)
    single, pairs = synthetic_sets(0)
    env = ArenaEnv(cfg, model, build_demo_data(model, layout, single, pairs, cfg.sim.policy_hz).pool, names)
    sessions = [session(Path(policy_dir) / f"{f}.onnx") for f in names.FIGHTERS]
    raw = env.reset_to_keyframe(names.STAND_KEY, 0.0)
    bout = Bout()
    F = env.num_fighters
    for k in range(round(seconds * cfg.sim.policy_hz)):
        state = [tuple(t[0, f : f + 1].numpy() for t in raw) for f in range(F)]
        ctrl = np.stack([sessions[f].run(["ctrl"], dict(zip(INPUTS, state[f] + state[1 - f])))[0][0] for f in range(F)])
        out = env.step_ctrl(ctrl[None])
        bout.xpos.append(env.xpos[0].copy() if not out.done[0] else _positions(model, env, out))
        for f, _glove, b in zip(*np.nonzero(out.hits_by_body[0])):
            body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, env.target_body_ids(1 - f)[b])
            bout.events.append((k, "hit", names.FIGHTERS[f], body))
        for f in range(F):
            if bool(out.terminated[0, f]):
                bout.events.append((k, "fall", names.FIGHTERS[f], ""))
        if bool(out.done[0]):
            break
        raw = out.raw
    return bout


def _positions(model: mujoco.MjModel, env, out) -> np.ndarray:
    """Every body position of the state reached before the auto-reset (next_raw holds the
    fighters' bodies only: the world body stays at the origin)."""
    xpos = np.zeros((model.nbody, 3))
    nxt = out.next_raw.xpos[0].double().numpy()
    for f in range(env.num_fighters):
        xpos[env._body_idx[f]] = nxt[f]
    return xpos


def write_bout(bout: Bout, path: Path) -> None:
    lines = [f"aip-bout 1 {len(bout.xpos)} {bout.xpos[0].shape[0] if bout.xpos else 0}"]
    for k, x in enumerate(bout.xpos):
        lines.append(f"step {k}")
        lines.append(" ".join(f"{v:.17g}" for v in x.ravel()))
        lines += [f"{kind} {k} {who} {body}".rstrip() for (s, kind, who, body) in bout.events if s == k]
    Path(path).write_text("\n".join(lines) + "\n")


def read_bout(path: Path) -> Bout:
    lines = Path(path).read_text().splitlines()
    head = lines[0].split()
    if head[:2] != ["aip-bout", "1"]:
        raise ValueError(f"{path}: expected the header 'aip-bout 1 STEPS NBODY', found {lines[0]!r}")
    nbody = int(head[3])
    bout = Bout()
    i = 1
    while i < len(lines):
        word = lines[i].split()
        if word and word[0] == "step":
            bout.xpos.append(np.array(lines[i + 1].split(), dtype=float).reshape(nbody, 3))
            i += 2
            continue
        if word and word[0] in ("hit", "fall"):
            bout.events.append((int(word[1]), word[0], word[2], word[3] if len(word) > 3 else ""))
        i += 1
    return bout


def compare(trainer: Bout, runtime: Bout, policy_hz: float, at_s: tuple[float, ...]) -> dict:
    """Largest body deviation (m) up to each time of at_s (as far as both bouts last, and until
    the first fall of either), the first event that differs, and the number of steps compared."""
    falls = [s for s in (trainer.first_fall(), runtime.first_fall()) if s is not None]
    last = min(len(trainer.xpos), len(runtime.xpos), (min(falls) + 1) if falls else 10**9)
    dev = np.array([np.abs(trainer.xpos[k] - runtime.xpos[k]).max() for k in range(last)])
    out = {"steps": last}
    for t in at_s:
        n = min(last, round(t * policy_hz))
        out[t] = float(dev[:n].max()) if n else float("nan")
    a = sorted(e for e in trainer.events if e[0] < last)
    b = sorted(e for e in runtime.events if e[0] < last)
    out["first_difference"] = next(
        (f"step {x[0] if x else y[0]}: trainer {x or '-'}, runtime {y or '-'}" for x, y in _zip_longest(a, b) if x != y),
        "none",
    )
    out["trainer_events"], out["runtime_events"] = len(a), len(b)
    out["first_event"] = f"{a[0]}" if a else "none"
    return out


def _zip_longest(a: list, b: list):
    for i in range(max(len(a), len(b))):
        yield (a[i] if i < len(a) else None), (b[i] if i < len(b) else None)

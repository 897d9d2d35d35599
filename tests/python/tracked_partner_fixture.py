"""Closed-loop fixture of the tracked drive: the trainer's tracked partner (aip.tracked_partner)
plays the demo's script from the stand keyframe for 1.5 s (or until a fall), and the runtime (the C++ core's
Arena with PuppetDrive::kTracked, godot_plugin/tests/test_tracked_partner_parity.cpp) must
reproduce its body positions.

    write_tracked_partner_fixture(out, tracker_pt, tracker_onnx)

Writes `out/tracked_partner_rollout.txt`:
    aip-tracked-partner-rollout 1 <policy steps> <substeps> <nbody> <tick substeps>
    <line per policy step: every body position (nbody x 3) after the step>
Setting (both sides): every body of the arena starts at the `stand` keyframe with zero velocity;
red is passive (its ctrl the keyframe's) and moved 20 m along +y so that nothing touches blue;
blue is the tracked partner: its clip player is reset to its own pose, the demo's script (from its
first entry) plays one game tick every <tick substeps> physics steps, auto-face aims at red's root,
the tracker of `tracker_onnx` (an export of `tracker_pt`) drives it once per policy step, and the
clip is held within 0.25 m of blue's root before each physics step.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import torch

from aip import command_player as cp
from aip import features as feat
from aip import names
from aip.config import load_config
from aip.demo_data import build_demo_data, synthetic_sets
from aip.env import ArenaEnv, ArenaLayout, load_arena
from aip.tracked_partner import TICK_SUBSTEPS

SECONDS = 1.5
RED_SHIFT_Y_M = 20.0


def write_tracked_partner_fixture(out: Path, tracker_pt: Path, clips: Path) -> Path:
    cfg = load_config(None, ["env.num_envs=1", "env.partner_frac=0.5", "env.partner_drive=tracked",
                             f"env.partner_tracker={tracker_pt}", f"env.partner_clips={clips}",
                             "env.partner_fighters=[\"blue\"]", "env.episode_s=100.0"])  # fmt: skip
    model, _ = load_arena(cfg)
    layout = ArenaLayout.from_model(model, names)
    single, pairs = synthetic_sets(0)
    env = ArenaEnv(cfg, model, build_demo_data(model, layout, single, pairs, cfg.sim.policy_hz).pool, names)
    env.reset_to_keyframe(names.STAND_KEY)
    red, blue = names.FIGHTERS.index("red"), names.FIGHTERS.index("blue")
    q = env.qpos.copy()
    q[0, env._qpos_idx[red][1]] += RED_SHIFT_Y_M
    env.qpos[:] = q
    env.batch.forward(stage=mujoco.mjtStage.mjSTAGE_VEL)
    env.hold_as_partner(blue)
    t = env.tracked
    t.command_player[0] = cp.ScriptPlayer(cp.DEMO_SCRIPT, 0)
    # red passive: its ctrl the keyframe's (through the action mapping: to float32 precision)
    key_ctrl = model.key_ctrl[model.key(names.STAND_KEY).id]
    red_action = feat.ctrl_to_action(
        torch.from_numpy(key_ctrl[env._act_idx[red]]).float(), env.ctrl_low[red], env.ctrl_high[red]
    )
    steps = round(SECONDS * cfg.sim.policy_hz)
    rows = []
    for _ in range(steps):
        actions = torch.zeros(1, 2, env.act_size)
        actions[0, red] = red_action
        state = env.step(actions)
        if bool(state.done[0]):
            break  # a fall ends the bout (the state is reset): the rollout stops before it
        rows.append(" ".join(f"{v:.17g}" for v in env.xpos[0].ravel()))
    header = f"aip-tracked-partner-rollout 1 {len(rows)} {env.substeps} {model.nbody} {TICK_SUBSTEPS}"
    path = out / "tracked_partner_rollout.txt"
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


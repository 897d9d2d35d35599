"""Closed-loop fixture of commanded fighters: both boxers of the trainer's environment
(env.fighter_drive = "commanded", aip.commanded_fighters) choose clip-player commands by their
commanders (torch, the deterministic argmax) and follow them by the shipped tracker (torch) from
the stand keyframe; the runtime (the C++ core's Arena with ControlMode::kCommanded, the
commanders' and the tracker's ONNX exports: godot_plugin/tests/test_commanded_parity.cpp) must
choose the same actions and reproduce the state.

    payload = commander_payload(path)          a smoke-config commander pair, decisive logits
    write_commanded_fixture(out, policy_pt)    the trainer's rollout

Writes `out/commanded_rollout.txt`:
    aip-commanded-rollout 1 <policy steps> <substeps> <nq> <decision steps> <fighters>
    <line per policy step: the action of each fighter (-1 where it did not decide: not a decision
     step, or with env.commit_moves its clip player playing a move), then the
     arena's whole qpos (nq) after the step>
Setting (both sides): every body at the `stand` keyframe at rest with its ctrl; each clip player
reset to its boxer's pose; from policy step 0 every `decision steps` policy steps each fighter's
commander reads both raw states and its argmax is issued at the step's first game tick.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import torch

from aip import names
from aip.agent import AIPAgent
from aip.config import load_config
from aip.env import observations

REPO = Path(__file__).resolve().parents[2]
SMOKE = REPO / "trainer" / "configs" / "smoke_commanded.toml"
SECONDS = 1.5
LOGIT_SCALE = 0.5  # std of the redrawn last layer: logits that differ by units, so argmax varies


def make_agent(clips: Path, policy_pt: Path | None = None, commit_moves: bool = False) -> AIPAgent:
    cfg = load_config(SMOKE, ["env.num_envs=1", "env.data_source=synthetic", "sim.num_threads=1",
                              f"env.fighter_clips={clips}", "env.episode_s=100.0", "run.progress_bar=false",
                              f"env.commit_moves={'true' if commit_moves else 'false'}"])  # fmt: skip
    agent = AIPAgent(cfg)
    if policy_pt is not None:
        payload = torch.load(policy_pt, weights_only=False)
        for actor, state in zip(agent.actors, payload["actors"]):
            actor.load_state_dict(state)
    return agent


def commander_payload(path: Path, clips: Path, seed: int = 0, commit_moves: bool = False) -> Path:
    """An untrained smoke commander pair whose last layers are redrawn (seeded) so that their
    argmax changes with the state, saved as a policy file at path."""
    agent = make_agent(clips, commit_moves=commit_moves)
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for actor in agent.actors:
            last = actor.net[-1]
            last.weight.copy_(torch.randn(last.weight.shape, generator=g) * LOGIT_SCALE)
            last.bias.zero_()
    torch.save(agent.policy_payload(), path)
    return path


def export_commander_pair(out: Path, clips: Path, states: int, commit_moves: bool = False) -> subprocess.CompletedProcess:
    """commander_payload's pair exported into out by export_onnx.py on synthetic parity states."""
    policy = commander_payload(out / "policy.pt", clips, commit_moves=commit_moves)
    return subprocess.run([sys.executable, str(REPO / "export" / "export_onnx.py"), str(policy), "-o", str(out),
                           "--synthetic-states", "--states", str(states)], capture_output=True, text=True, timeout=300)  # fmt: skip


def write_commanded_fixture(out: Path, policy_pt: Path, clips: Path, commit_moves: bool = False) -> Path:
    agent = make_agent(clips, policy_pt, commit_moves)
    env = agent.env
    env.reset_to_keyframe(names.STAND_KEY)
    decide_every = env.commanded.decision_steps
    steps = round(SECONDS * agent.cfg.sim.policy_hz)
    rows = []
    for _step in range(steps):
        obs = observations(env.spec, env.gather())
        actions, _ = agent.act(obs, deterministic=True)
        state = env.step(actions)
        if bool(state.done[0]):
            break  # a fall ends the bout (the state is reset): the rollout stops before it
        issued = [int(a) if d else -1 for a, d in zip(actions[0], state.decided[0])]
        rows.append(" ".join([*(str(a) for a in issued), *(f"{v:.17g}" for v in env.qpos[0])]))
    header = (f"aip-commanded-rollout 1 {len(rows)} {env.substeps} {env.model.nq} {decide_every} "
              f"{env.num_fighters}")  # fmt: skip
    path = out / "commanded_rollout.txt"
    path.write_text("\n".join([header, *rows]) + "\n")
    return path

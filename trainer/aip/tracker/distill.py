"""Distillation of trackers into one (`tracker.teacher_data`, `tracker.teacher_commanded`).

The tracker runs on the data clips and on the clip player's references want different teachers
today: one run tracks the capture best, another the clip player under the command players
(docs/trainer.md "Tracker runs"). A distillation run keeps the tracker env and rollout as they are
(the student acts, with its exploration noise, so the states are the student's own: DAgger) and
replaces PPO's actor update by a regression of the student's mean action on the teacher's: the
commanded teacher on the rows of fighters following a command player, the data teacher on the
others. The critic keeps learning the student's returns (aip.ppo with no actors), so a PPO run can
continue from the result with `--init-from`.
"""

from __future__ import annotations

from pathlib import Path

import torch
from torch import nn

from aip.distributed import SINGLE, Ranks
from aip.networks import Actor
from aip.ppo import minibatch_indices
from aip.tracker.policy import load_tracker


class Teachers:
    """The teachers' actors: labels for a rollout's observations."""

    def __init__(self, data_path: str, commanded_path: str, payload_of_student: dict, device: torch.device):
        self.paths = {"data": data_path, "commanded": commanded_path or data_path}
        self.actors: dict[str, Actor] = {}
        for which, path in self.paths.items():
            tracker, payload = load_tracker(Path(path))
            for key in ("obs_size", "act_size", "feature_spec", "tracker_spec"):
                if payload[key] != payload_of_student[key]:
                    raise ValueError(
                        f"tracker.teacher_{which} = {path}: its {key} {payload[key]} is not this run's "
                        f"{payload_of_student[key]} (a teacher sees what the student sees)"
                    )
            self.actors[which] = tracker.actor.to(device).eval()
        self.act_size = payload_of_student["act_size"]

    @torch.no_grad()
    def labels(self, obs: torch.Tensor, commanded: torch.Tensor) -> torch.Tensor:
        """(..., A) the teachers' mean actions for observations (..., O); commanded (...) bool
        picks the commanded teacher's."""
        if self.paths["commanded"] == self.paths["data"]:
            return self.actors["data"](obs)
        out = torch.empty(obs.shape[:-1] + (self.act_size,), device=obs.device)
        for which, rows in (("data", ~commanded), ("commanded", commanded)):
            if rows.any():  # each teacher on its own rows only
                out[rows] = self.actors[which](obs[rows])
        return out


def distill_update(
    actor: Actor,
    opt: torch.optim.Optimizer,
    obs: torch.Tensor,
    target: torch.Tensor,
    commanded: torch.Tensor,
    epochs: int,
    minibatches: int,
    max_grad_norm: float,
    generator: torch.Generator,
    ranks: Ranks = SINGLE,
) -> dict[str, float]:
    """Epochs of minibatch steps on the mean squared error between the actor's mean and the
    teachers' (rows (B, O), (B, A), commanded (B,)); with several ranks the step of the union's
    mean loss. Returns the loss over all rows, and over each kind of episode, before and after."""

    def losses() -> dict[str, float]:
        with torch.no_grad():
            err = ((actor(obs) - target) ** 2).mean(-1)
            out = {"loss": float(err.mean())}
            for name, rows in (("data", ~commanded), ("commanded", commanded)):
                if rows.any():
                    out[f"loss_{name}"] = float(err[rows].mean())
            return out

    before = losses()
    for _ in range(epochs):
        for idx in minibatch_indices(obs.shape[0], minibatches, generator):
            idx = idx.to(obs.device)
            loss = ((actor(obs[idx]) - target[idx]) ** 2).mean()
            opt.zero_grad(set_to_none=True)
            (loss * ranks.share(torch.tensor(float(len(idx))))).backward()
            ranks.average_grads(actor)
            nn.utils.clip_grad_norm_(actor.parameters(), max_grad_norm)
            opt.step()
    after = losses()
    metrics = {f"distill/{k}_before": v for k, v in before.items()}
    metrics.update({f"distill/{k}": v for k, v in after.items()})
    return metrics

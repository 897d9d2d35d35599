"""DeepMimic's tracking reward (Peng et al. 2018) and the tracker's early-termination rule.

Per fighter and step, with hats for the reference at the same time:

    pose  exp(-k_pose  * sum_j (q^_j - q_j)^2)                   hinge angles
    vel   exp(-k_vel   * sum_j (w^_j - w_j)^2)                   hinge rates
    end   exp(-k_end   * sum_e |(p^_e - p^_root) - (p_e - p_root)|^2)   head, gloves, feet
    root  exp(-k_root_pos * |p^_root - p_root|^2 - k_root_rot * angle(R^_root, R_root)^2)
    com   exp(-k_com   * |c^ - c|^2)                              centre of mass

    r = w_pose pose + w_vel vel + w_end end + w_root root + w_com com

An episode of a fighter ends (no bootstrap) when any of its bodies is farther than
`max_body_error_m` from the reference's (world positions), besides the arena's fall rule.

numpy arrays (the CPU backend) or torch tensors (the warp backend, on its device) through aip.xp:
the same code on both, the numpy results unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from aip import xp

TERMS = ("pose", "vel", "end", "root", "com")


@dataclass
class Sample:
    """One side of the comparison, (n, ...) numpy arrays or tensors: the simulated fighter or its reference."""

    qpos: np.ndarray  # (n, 35)
    qvel: np.ndarray  # (n, 34)
    xpos: np.ndarray  # (n, B, 3) world
    com: np.ndarray  # (n, 3)


def root_angle(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """(n,) angle (rad) of the rotation between two root orientations (wxyz)."""
    dot = abs((q_a * q_b).sum(-1)) / (xp.norm(q_a) * xp.norm(q_b) + 1e-12)
    return 2.0 * xp.ns(dot).arccos(xp.clip(dot, 0.0, 1.0))


def reward_terms(sim: Sample, ref: Sample, key_rows, cfg) -> dict[str, np.ndarray]:
    """(n,) each term of TERMS; cfg: the TrackerConfig (k_* scales). key_rows: the key bodies'
    rows of xpos (a sequence, or an index tensor on the tensors' device)."""
    X = xp.ns(sim.qpos)
    dq = ref.qpos[:, 7:] - sim.qpos[:, 7:]
    dw = ref.qvel[:, 6:] - sim.qvel[:, 6:]
    key = key_rows if isinstance(key_rows, torch.Tensor) else list(key_rows)
    ends_sim = sim.xpos[:, key] - sim.xpos[:, :1]
    ends_ref = ref.xpos[:, key] - ref.xpos[:, :1]
    d_root = ((ref.qpos[:, 0:3] - sim.qpos[:, 0:3]) ** 2).sum(-1)
    angle = root_angle(ref.qpos[:, 3:7], sim.qpos[:, 3:7])
    return {
        "pose": X.exp(-cfg.k_pose * (dq**2).sum(-1)),
        "vel": X.exp(-cfg.k_vel * (dw**2).sum(-1)),
        "end": X.exp(-cfg.k_end * ((ends_ref - ends_sim) ** 2).sum((-1, -2))),
        "root": X.exp(-cfg.k_root_pos * d_root - cfg.k_root_rot * angle**2),
        "com": X.exp(-cfg.k_com * ((ref.com - sim.com) ** 2).sum(-1)),
    }


def total_reward(terms: dict[str, np.ndarray], cfg) -> np.ndarray:
    return sum(getattr(cfg, f"w_{k}") * terms[k] for k in TERMS)


def body_drift(sim_xpos: np.ndarray, ref_xpos: np.ndarray) -> np.ndarray:
    """(n, B) world distance of each body from the reference's (the termination rule's)."""
    return xp.norm(sim_xpos - ref_xpos)


def body_pose_error(sim_xpos: np.ndarray, ref_xpos: np.ndarray) -> np.ndarray:
    """(n, B) distance of each body from the reference's, both taken relative to their root
    (the evaluation's body-position error; root drift is reported on its own)."""
    return xp.norm((sim_xpos - sim_xpos[:, :1]) - (ref_xpos - ref_xpos[:, :1]))


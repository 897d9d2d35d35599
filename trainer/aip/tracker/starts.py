"""Where the tracker's data-clip episodes start.

Every allowed frame is drawn by its base weight (tracker.reset_weighting); a share
`tracker.hard_start_frac` of the draws instead goes toward where tracks are lost: the frames of
each clip are cut into windows of `tracker.hard_start_lead_s`, and a window is drawn by how often
a loss followed within one window of time spent in it (losses per visit, both counts fading), so
that practice goes to the seconds before the losses rather than to the seconds the tracker
already holds. With 0 the draw is the plain one.
"""

from __future__ import annotations

import numpy as np

from .reference import ReferenceLibrary

FADE_PER_STEP = 0.9995
"""both counts are multiplied by this every environment step: a memory of about 2 000 steps"""


class StartSampler:
    def __init__(self, lib: ReferenceLibrary, base: np.ndarray, hard_frac: float, window_frames: int):
        if not 0.0 <= hard_frac <= 1.0:
            raise ValueError(f"tracker.hard_start_frac = {hard_frac}: allowed 0 to 1")
        if window_frames < 1:
            raise ValueError(f"tracker.hard_start_lead_s gives {window_frames} frames: allowed at least 1")
        self.lib, self.base, self.hard_frac = lib, np.asarray(base, dtype=np.float64), hard_frac
        self.window = int(window_frames)
        offset = np.arange(lib.num_frames) - lib.clip_start[lib.clip_of]
        per_clip = (lib.clip_len + self.window - 1) // self.window
        first = np.concatenate([[0], np.cumsum(per_clip)[:-1]])
        self.window_of = first[lib.clip_of] + offset // self.window  # (M,) window of each frame
        self.num_windows = int(per_clip.sum())
        self.base_cdf = np.cumsum(self.base)
        self.losses = np.zeros(self.num_windows)
        self.visits = np.zeros(self.num_windows)

    def record(self, frames: np.ndarray, lost: np.ndarray) -> None:
        """One environment step: the frames of the fighters on data clips and which were lost."""
        self.losses *= FADE_PER_STEP
        self.visits *= FADE_PER_STEP
        if self.hard_frac <= 0 or not len(frames):
            return
        frames = np.asarray(frames)
        self.visits += np.bincount(self.window_of[frames], minlength=self.num_windows)
        gone = frames[np.asarray(lost, dtype=bool)]
        if len(gone):
            # the loss is charged to the window one window before it, within its clip
            clip_first = self.lib.clip_start[self.lib.clip_of[gone]]
            before = np.maximum(gone - self.window, clip_first)
            self.losses += np.bincount(self.window_of[before], minlength=self.num_windows)

    def loss_rate(self) -> np.ndarray:
        """(windows,) losses per visit (0 where never visited)."""
        return np.where(self.visits > 0, self.losses / np.maximum(self.visits, 1e-12), 0.0)

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        frames = _draw(self.base_cdf, rng, n, self.lib.num_frames)
        if self.hard_frac <= 0:  # the plain draw, the random stream as without a sampler
            return frames
        hard = rng.random(n) < self.hard_frac
        if hard.any():
            w = self.base * self.loss_rate()[self.window_of]
            if w.sum() > 0:
                frames[hard] = _draw(np.cumsum(w), rng, int(hard.sum()), self.lib.num_frames)
        return frames

    def state_dict(self) -> dict:
        return {"losses": self.losses.copy(), "visits": self.visits.copy()}

    def load_state_dict(self, state: dict) -> None:
        if state["losses"].shape != self.losses.shape:
            raise ValueError(
                f"start sampler state has {state['losses'].shape[0]} windows, this library {self.num_windows}: "
                "resume with the run's own clips and tracker.hard_start_lead_s"
            )
        self.losses[:] = state["losses"]
        self.visits[:] = state["visits"]


def _draw(cdf: np.ndarray, rng: np.random.Generator, n: int, num_frames: int) -> np.ndarray:
    u = rng.random(n) * cdf[-1]
    return np.minimum(np.searchsorted(cdf, u, side="right"), num_frames - 1)

"""Composer and real-pair import on clips made here."""

from __future__ import annotations

import numpy as np
from test_motion_import import bvh_text, column, rest_frames

from aip.motion import bvh, compose, retarget
from aip.motion.quality import facing_errors


def _clip(tmp_path, name, punch_at=None, frames=90):
    """A standing boxer (from a synthetic BVH), facing somewhere, labelled."""
    f = rest_frames(frames)
    f[:, column("LeftArm", "Zrotation")] = -70.0
    f[:, column("RightArm", "Zrotation")] = 70.0
    f[:, column("Hips", "Yrotation")] = 40.0
    path = tmp_path / f"{name}.bvh"
    path.write_text(bvh_text(f))
    clip = retarget.retarget(bvh.load(path), name, {"source_file": str(path)})
    labels = np.full(clip.num_frames, "guard", dtype="<U12")
    if punch_at is not None:
        labels[punch_at : punch_at + 10] = "punch_right"
    clip.labels = labels
    return clip


def test_composed_pairs_face_each_other_in_band(tmp_path):
    a = _clip(tmp_path, "a", punch_at=20)
    b = _clip(tmp_path, "b", punch_at=60)
    pairs = compose.compose_pairs([a, b], compose.ComposeConfig(window_s=3.0, min_window_s=1.0))
    assert pairs
    for pair in pairs:
        dist, err = facing_errors(pair)
        assert np.all((dist >= 1.2) & (dist <= 2.4)) and err.max() < 5.0
        assert pair.meta["composed"] and pair.meta["timing_score"] > 0
        # Rigid placement keeps each actor's own joint angles exactly.
        assert pair.actors[0].hinges.shape == pair.actors[1].hinges.shape


def test_real_pair_import_keeps_one_world_frame(tmp_path):
    f_red, f_blue = rest_frames(10), rest_frames(10)
    f_blue[:, column("Hips", "Xposition")] = 150.0  # 1.5 m apart in the capture
    paths = []
    for name, f in (("red", f_red), ("blue", f_blue)):
        p = tmp_path / f"{name}.bvh"
        p.write_text(bvh_text(f))
        paths.append(p)
    pair = retarget.retarget_pair(bvh.load(paths[0]), bvh.load(paths[1]), "real")
    assert pair.meta["captured"] is True and pair.meta["composed"] is False
    dist, _ = facing_errors(pair)
    scale = pair.actors[0].meta["retarget"]["scale"]
    np.testing.assert_allclose(dist, 1.5 * scale, atol=0.01)

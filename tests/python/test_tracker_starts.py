"""The tracker's start sampler: failure-weighted starts toward the windows before lost tracks."""

import numpy as np
import pytest

from aip.tracker import starts
from aip.tracker.reference import ReferenceLibrary
from aip.tracker.starts import StartSampler


def _library(lengths=(30, 50, 20)) -> ReferenceLibrary:
    M = sum(lengths)
    start = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    return ReferenceLibrary(
        qpos=np.zeros((M, 35)), qvel=np.zeros((M, 34)), xpos=np.zeros((M, 2, 3)), com=np.zeros((M, 3)),
        weight=np.ones(M), clip_of=np.repeat(np.arange(len(lengths)), lengths),
        clip_start=start, clip_len=np.array(lengths), names=[f"c{i}" for i in range(len(lengths))],
    )  # fmt: skip


def test_windows_are_cut_within_each_clip():
    lib = _library()
    s = StartSampler(lib, np.ones(lib.num_frames), 0.5, 10)
    assert s.num_windows == 3 + 5 + 2
    assert s.window_of[0] == 0 and s.window_of[29] == 2 and s.window_of[30] == 3  # clip 1 starts a window
    assert s.window_of[-1] == s.num_windows - 1


def test_no_hard_share_draws_as_the_plain_weighted_draw():
    lib = _library()
    base = np.arange(lib.num_frames, dtype=float)
    s = StartSampler(lib, base, 0.0, 10)
    s.record(np.array([40, 41]), np.array([True, True]))  # recorded but not used
    got = s.draw(np.random.default_rng(3), 500)
    rng = np.random.default_rng(3)
    cdf = np.cumsum(base)
    expect = np.minimum(np.searchsorted(cdf, rng.random(500) * cdf[-1], side="right"), lib.num_frames - 1)
    np.testing.assert_array_equal(got, expect)


def test_hard_draws_go_to_the_window_before_the_losses():
    lib = _library()
    s = StartSampler(lib, np.ones(lib.num_frames), 1.0, 10)
    visited = np.arange(lib.num_frames)
    for _ in range(20):  # every frame visited, losses only at frame 55 (clip 1, its third window)
        s.record(visited, visited == 55)
    frames = s.draw(np.random.default_rng(0), 2000)
    assert set(np.unique(frames)) <= set(range(40, 50))  # clip 1's second window: 10 s before 55
    # a loss in a clip's first window is charged to that window, never to the clip before
    s2 = StartSampler(lib, np.ones(lib.num_frames), 1.0, 10)
    s2.record(visited, visited == 32)
    assert set(np.unique(s2.draw(np.random.default_rng(0), 500))) <= set(range(30, 40))


def test_hard_share_mixes_with_the_plain_draw_and_respects_the_base_weights():
    lib = _library()
    base = np.ones(lib.num_frames)
    base[40:45] = 0.0  # frames a reset may not use
    s = StartSampler(lib, base, 0.5, 10)
    visited = np.arange(lib.num_frames)
    s.record(visited, visited == 55)
    frames = s.draw(np.random.default_rng(1), 4000)
    in_window = np.isin(frames, np.arange(45, 50))
    assert 0.45 < in_window.mean() < 0.6  # half hard (all there), half plain (5 of 95 allowed frames)
    assert not np.isin(frames, np.arange(40, 45)).any()


def test_counts_fade_and_survive_a_resume():
    lib = _library()
    s = StartSampler(lib, np.ones(lib.num_frames), 0.5, 10)
    s.record(np.array([55]), np.array([True]))
    before = s.losses.sum()
    for _ in range(100):
        s.record(np.array([], dtype=np.int64), np.array([], dtype=bool))
    assert s.losses.sum() == pytest.approx(before * starts.FADE_PER_STEP**100)
    t = StartSampler(lib, np.ones(lib.num_frames), 0.5, 10)
    t.load_state_dict(s.state_dict())
    np.testing.assert_array_equal(t.loss_rate(), s.loss_rate())
    with pytest.raises(ValueError, match="windows"):
        StartSampler(lib, np.ones(lib.num_frames), 0.5, 5).load_state_dict(s.state_dict())


def test_bad_settings_are_refused():
    lib = _library()
    with pytest.raises(ValueError, match="hard_start_frac"):
        StartSampler(lib, np.ones(lib.num_frames), 1.5, 10)
    with pytest.raises(ValueError, match="hard_start_lead_s"):
        StartSampler(lib, np.ones(lib.num_frames), 0.5, 0)

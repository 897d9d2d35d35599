"""Features from raw state: shapes, heading invariance, agreement with MuJoCo, no NaN."""

from __future__ import annotations

import itertools
import math

import mujoco
import numpy as np
import pytest
import torch

from aip import features as feat
from aip import names
from aip.character import ASSET_DIR
from aip.demo_data import Kinematics, synthetic_sets
from aip.env import ArenaLayout, place
from aip.features import RawState


@pytest.fixture(scope="module")
def arena():
    model = mujoco.MjModel.from_xml_path(str(ASSET_DIR / "arena.xml"))
    return model, ArenaLayout.from_model(model, names)


def random_states(layout, n=16, seed=0):
    """n random arena states (both fighters) with body positions from forward kinematics."""
    rng = np.random.default_rng(seed)
    single, _ = synthetic_sets(seed)
    q = np.concatenate([c.qpos for c, _ in single])
    v = np.concatenate([c.qvel() for c, _ in single])
    idx = rng.integers(0, len(q), size=(n, 2))
    qpos, qvel = q[idx], v[idx] + rng.normal(0, 0.3, size=(n, 2, v.shape[1]))
    # random placement and full random root orientations (not only yaw)
    quat = rng.normal(size=(n, 2, 4))
    qpos[..., 3:7] = quat / np.linalg.norm(quat, axis=-1, keepdims=True)
    qpos[..., 0:2] = rng.uniform(-2, 2, size=(n, 2, 2))
    return qpos, qvel


def raw_of(model, layout, qpos, qvel):
    return Kinematics(model, layout).raw(qpos, qvel)


def test_sizes_and_layout(arena):
    _, layout = arena
    spec = layout.spec
    assert spec.self_size == 84 and spec.relative_size == 26 and spec.obs_size == 194
    assert spec.disc_common_size == 168 and spec.disc_int_size == 278
    ranges = list(spec.layout().values())
    assert ranges[0][0] == 0 and ranges[-1][1] == spec.obs_size
    assert all(a[1] == b[0] for a, b in itertools.pairwise(ranges))


def test_shapes_and_finite(arena):
    model, layout = arena
    raw = raw_of(model, layout, *random_states(layout))
    obs = feat.observation_both(layout.spec, raw)
    assert obs.shape == (16, 2, 194)
    assert torch.isfinite(obs).all()
    # any leading batch shape
    one = RawState(*(t[:4].reshape((2, 2) + t.shape[1:]) for t in raw))
    assert feat.observation_both(layout.spec, one).shape == (2, 2, 2, 194)


def test_observation_both_equals_per_fighter(arena):
    model, layout = arena
    raw = raw_of(model, layout, *random_states(layout))
    both = feat.observation_both(layout.spec, raw)
    for f in range(2):
        me = RawState(*(t[:, f] for t in raw))
        opp = RawState(*(t[:, 1 - f] for t in raw))
        torch.testing.assert_close(both[:, f], feat.observation(layout.spec, me, opp))


def test_the_exporters_form_is_the_observation(arena):
    """observation_program (the exporter's sums of products, a few large operations) gives the
    observation: self | self(opp) | relative, in float32 and to rounding in float64."""
    model, layout = arena
    spec = layout.spec
    raw = raw_of(model, layout, *random_states(layout, n=64, seed=4))
    me, opp = (RawState(*(t[:, f] for t in raw)) for f in (0, 1))
    blocks = torch.cat([feat.self_features(spec, me), feat.self_features(spec, opp), feat.relative_features(spec, me, opp)], -1)
    torch.testing.assert_close(feat.observation(spec, me, opp), blocks)
    program = feat.observation_program(spec)
    torch.testing.assert_close(program(feat.raw_vector(me, opp)), blocks, atol=2e-5, rtol=1e-5)
    me64, opp64 = (RawState(*(t.double() for t in r)) for r in (me, opp))
    blocks64 = torch.cat([feat.self_features(spec, me64), feat.self_features(spec, opp64), feat.relative_features(spec, me64, opp64)], -1)
    got64 = program.double()(feat.raw_vector(me64, opp64))
    torch.testing.assert_close(got64, blocks64, atol=1e-6, rtol=1e-6)


def test_the_trackers_exporter_form_is_its_observation(arena):
    """tracker_program gives tracker_observation (self block, then each reference frame)."""
    from aip.tracker.features import TrackerSpec, tracker_observation, tracker_program

    model, layout = arena
    spec = layout.spec
    tspec = TrackerSpec((1, 3, 10), 0.3)
    raw = raw_of(model, layout, *random_states(layout, n=32, seed=5))
    me, opp = (RawState(*(t[:, f] for t in raw)) for f in (0, 1))
    refs = torch.stack([opp.qpos, me.qpos * 0.9 + 0.1 * opp.qpos, opp.qpos.flip(0)], dim=1)
    refs[..., 3:7] = torch.nn.functional.normalize(refs[..., 3:7], dim=-1)
    want = tracker_observation(spec, me, refs)
    one = torch.ones(me.qpos.shape[0], 1)
    program = tracker_program(spec, tspec)
    got = program(torch.cat([me.qpos, me.qvel, me.xpos.flatten(-2), refs.flatten(-2), one], -1))
    torch.testing.assert_close(got, want, atol=2e-5, rtol=1e-5)


def test_heading_invariance(arena):
    """Turning and moving both fighters together leaves every feature unchanged."""
    model, layout = arena
    qpos, qvel = random_states(layout)
    rng = np.random.default_rng(1)
    yaw = rng.uniform(-math.pi, math.pi, size=len(qpos))
    shift = rng.uniform(-3, 3, size=(len(qpos), 2))
    q2, v2 = qpos.copy(), qvel.copy()
    for f in range(2):
        q2[:, f], v2[:, f] = place(qpos[:, f], qvel[:, f], yaw, shift, np.zeros((len(qpos), 2)))
    a = feat.observation_both(
        layout.spec, RawState(*(t.double() for t in raw_of(model, layout, qpos, qvel)))
    )
    b = feat.observation_both(
        layout.spec, RawState(*(t.double() for t in raw_of(model, layout, q2, v2)))
    )
    torch.testing.assert_close(a, b, atol=1e-5, rtol=1e-5)
    # and a turn of one fighter alone does change the relative block
    q3 = qpos.copy()
    q3[:, 1], _ = place(qpos[:, 1], qvel[:, 1], yaw, qpos[:, 1, 0:2], qpos[:, 1, 0:2])
    c = feat.observation_both(
        layout.spec, RawState(*(t.double() for t in raw_of(model, layout, q3, qvel)))
    )
    rel = slice(2 * layout.spec.self_size, None)
    assert (a[:, 0, rel] - c[:, 0, rel]).abs().max() > 1e-2


def test_rotation_helpers_match_mujoco():
    rng = np.random.default_rng(2)
    q = rng.normal(size=(8, 4))
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    ours = feat.quat_to_mat(torch.from_numpy(q)).numpy()
    head = feat.heading_mat(torch.from_numpy(ours)).numpy()
    c, s = feat.heading_cos_sin(torch.from_numpy(q))
    for i in range(8):
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, q[i])
        np.testing.assert_allclose(ours[i], mat.reshape(3, 3), atol=1e-12)
        # the heading frame turns the forward axis onto +x in the floor plane
        fwd = head[i] @ mat.reshape(3, 3)[:, 0]
        assert abs(fwd[1]) < 1e-9 and fwd[0] > 0
        yaw = math.atan2(mat[3], mat[0])
        assert float(c[i]) == pytest.approx(math.cos(yaw)) and float(s[i]) == pytest.approx(
            math.sin(yaw)
        )


def test_self_block_values_at_rest(arena):
    """Hand-checkable values: a boxer at the keyframe, turned by 90 degrees."""
    model, layout = arena
    key = model.key_qpos[0]
    qpos = np.stack([key[layout.fighters[f].qpos_idx] for f in range(2)])[None]
    qpos[0, 0, 3:7] = [math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)]
    qvel = np.zeros((1, 2, 34))
    qvel[0, 0, 0:3] = [0.0, 1.0, 0.0]  # moving along +y = forward after the turn
    qvel[0, 0, 5] = 2.0  # yaw rate (local z)
    raw = raw_of(model, layout, qpos, qvel)
    s = feat.self_features(layout.spec, RawState(*(t[:, 0] for t in raw)))[0]
    assert s[0] == pytest.approx(qpos[0, 0, 2], abs=1e-6)
    torch.testing.assert_close(s[1:7], torch.tensor([1.0, 0, 0, 0, 0, 1.0]), atol=1e-6, rtol=0)
    torch.testing.assert_close(s[7:10], torch.tensor([1.0, 0, 0]), atol=1e-6, rtol=0)
    torch.testing.assert_close(s[10:13], torch.tensor([0, 0, 2.0]), atol=1e-6, rtol=0)


def test_action_to_ctrl_maps_ends_and_middle():
    lo, hi = torch.tensor([-1.0, 0.0]), torch.tensor([1.0, 2.0])
    a = torch.tensor([[-1.0, -1.0], [0.0, 0.0], [1.0, 1.0], [5.0, -5.0]])
    c = feat.action_to_ctrl(a, lo, hi)
    torch.testing.assert_close(c, torch.tensor([[-1.0, 0.0], [0.0, 1.0], [1.0, 2.0], [1.0, 0.0]]))
    torch.testing.assert_close(feat.ctrl_to_action(c[:3], lo, hi), a[:3])


class _Observation(torch.nn.Module):
    def __init__(self, spec):
        super().__init__()
        self.spec = spec

    def forward(self, qpos, qvel, xpos, opp_qpos, opp_qvel, opp_xpos):
        return feat.observation(
            self.spec, RawState(qpos, qvel, xpos), RawState(opp_qpos, opp_qvel, opp_xpos)
        )


def test_features_export_to_onnx(arena, tmp_path):
    """The observation exports to ONNX (what the exporter does) and ONNX Runtime agrees."""
    ort = pytest.importorskip("onnxruntime")
    model, layout = arena
    raw = raw_of(model, layout, *random_states(layout))
    inputs = (*(t[:, 0] for t in raw), *(t[:, 1] for t in raw))
    path = tmp_path / "obs.onnx"
    torch.onnx.export(
        _Observation(layout.spec),
        inputs,
        str(path),
        opset_version=17,
        dynamo=False,
        input_names=["qpos", "qvel", "xpos", "opp_qpos", "opp_qvel", "opp_xpos"],
        output_names=["obs"],
        dynamic_axes={
            n: {0: "batch"}
            for n in ["qpos", "qvel", "xpos", "opp_qpos", "opp_qvel", "opp_xpos", "obs"]
        },
    )
    sess = ort.InferenceSession(str(path))
    feeds = {i.name: t[:5].numpy() for i, t in zip(sess.get_inputs(), inputs)}
    (out,) = sess.run(None, feeds)
    ref = _Observation(layout.spec)(*(t[:5] for t in inputs)).numpy()
    np.testing.assert_allclose(out, ref, atol=1e-5)


@pytest.mark.mocap
def test_no_nan_on_dataset_frames(arena, mocap_dir):
    """Every frame of both datasets gives finite features."""
    dataset = pytest.importorskip("aip.motion.dataset")
    from aip.demo_data import build_demo_data, load_sets

    model, layout = arena
    single, pairs = load_sets("dataset")
    data = build_demo_data(model, layout, single, pairs, 30.0)
    assert torch.isfinite(data.common).all() and all(
        torch.isfinite(x).all() for x in data.interaction
    )
    assert dataset is not None

"""The datasets built from ../shared/mocap meet the quality thresholds of docs/motion_data.md."""

from __future__ import annotations

import numpy as np
import pytest

from aip.motion import bvh, dataset, labels, retarget
from aip.motion.clip import PairClip

pytestmark = pytest.mark.mocap

# Thresholds (justified in docs/motion_data.md).
PENETRATION_MAX_M = 0.005
SLIDE_MEAN_MAX_M_S = 0.30  # boxing in place
SLIDE_MEAN_MAX_TURNING_M_S = 0.60  # DeepMimic's CMU punch (pivots) and walk cycle
TURNING = {"deepmimic_punch", "deepmimic_walk"}
SELF_COLLISION_MAX_FRACTION = 0.05
CONTACT_MIN_FRACTION = 0.5


@pytest.fixture(scope="module")
def built(mocap_dir, tmp_path_factory):
    cache = tmp_path_factory.mktemp("data")
    result = dataset.build(dataset.DEFAULT_MANIFEST, mocap_dir, cache, sheets=False, progress=lambda s: None)
    return cache, result


def test_single_set_covers_the_boxing_material(built):
    _, result = built
    seconds = sum(c.duration_s for c, _ in result.single)
    assert seconds > 45.0, f"only {seconds:.1f} s of single-actor motion"
    toes = [c for c, _ in result.single if c.meta["source_file"].endswith("Boxing_Toes.bvh")]
    for clip in toes:  # the 22-28 s fall and floor section is left out
        start, end = clip.meta["time_range_s"]
        assert end <= 22.0 + 1e-6 or start >= 28.0 - 1e-6
    for clip, weight in result.single:
        assert clip.fps == 30.0 and weight > 0 and clip.meta["composed"] is False
        assert clip.meta["licence"] and clip.labels is not None


def test_every_clip_within_thresholds(built):
    _, result = built
    for q in result.single_quality:
        slide_max = SLIDE_MEAN_MAX_TURNING_M_S if q.name in TURNING else SLIDE_MEAN_MAX_M_S
        assert q.penetration_max_m <= PENETRATION_MAX_M, q.row()
        assert q.foot_slide_mean_m_s <= slide_max, q.row()
        assert q.limit_violations == 0, q.row()
        assert q.contact_fraction >= CONTACT_MIN_FRACTION, q.row()
        assert q.self_collision_frames <= SELF_COLLISION_MAX_FRACTION * q.seconds * 30 + 1, q.row()


def test_composed_pairs_meet_distance_and_facing_bands(built):
    _, result = built
    assert len(result.pairs) >= 6
    for (pair, _), q in zip(result.pairs, result.pair_quality, strict=True):
        assert pair.meta["composed"] is True and pair.meta["captured"] is False
        assert all(a.meta["composed"] for a in pair.actors)
        # Rigid placement keeps each actor's feet where its source window had them.
        for aq in q.actors:
            assert aq.penetration_max_m <= PENETRATION_MAX_M
        if "exchange" in pair.meta:  # an attack at reach and its answer (aip.motion.exchange)
            assert 0.7 <= q.distance_m["min"] and q.distance_m["max"] <= 1.8, q.row()
            assert q.facing_deg["max"] <= 60.0, q.row()
            continue
        assert 1.2 <= q.distance_m["min"] and q.distance_m["max"] <= 2.4, q.row()
        assert q.facing_deg["max"] <= 60.0 and q.facing_deg["p50"] <= 30.0, q.row()
        assert pair.meta["timing_score"] > 0.0


def test_the_interaction_set_holds_answered_attacks_at_reach(built):
    """Exchange pairs: attacks within reach, most of them met (the figure the report prints)."""
    from aip.motion import exchange

    _, result = built
    ex = [p for p, _ in result.pairs if "exchange" in p.meta]
    assert len(ex) >= 6 and {p.meta["exchange"]["attacker"] for p in ex} == {"red", "blue"}
    stats = exchange.response_stats([e for p in ex for e in exchange.pair_exchanges(p)])
    assert stats["within_reach"] >= len(ex) // 2 and stats["response_frac"] >= 0.6, stats
    assert "data_response_frac" in result.report and "data_distance_median_m" in result.report


def test_sets_load_back_from_the_cache(built):
    cache, result = built
    single = dataset.load_single_set(cache)
    pairs = dataset.load_pair_set(cache)
    assert [c.name for c, _ in single] == [c.name for c, _ in result.single]
    assert all(isinstance(p, PairClip) and p.qpos().shape[1] == 70 for p, _ in pairs)
    np.testing.assert_array_equal(single[0][0].qpos, result.single[0][0].qpos)


def test_labels_find_punches_and_steps(built):
    _, result = built
    found = set()
    for clip, _ in result.single:
        found |= set(clip.labels.tolist())
    assert {"guard", "punch_right", "punch_left"} <= found
    assert found & {"step_forward", "step_back", "step_left", "step_right"}
    assert found <= set(labels.LABELS)


def test_name_matching_agrees_with_explicit_maps(mocap_dir):
    for file, skeleton in (("single_actor/assimp/Boxing_Toes.bvh", "assimp_boxing"),
                           ("single_actor/bandai_namco/dataset-1_punch_normal_001.bvh", "bandai_namco")):
        motion = bvh.load(mocap_dir / file)
        assert retarget.find_map(motion)[0] == skeleton
        guessed = retarget.guess_map(motion)
        explicit = retarget.SKELETON_MAPS[skeleton]
        same = [k for k in explicit if guessed.get(k) == explicit[k]]
        # Spine may differ (first joint above the hips either way); every limb point agrees.
        assert len(same) >= len(explicit) - 2, (skeleton, guessed)

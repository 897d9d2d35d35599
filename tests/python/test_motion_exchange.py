"""Exchanges (aip.motion.exchange): attack onsets, how they are met, and the composed exchange
pairs that put an attack and its answer at the distance the punch needs."""

from __future__ import annotations

import numpy as np
from test_motion_compose import _clip

from aip.motion import exchange
from aip.motion.quality import facing_errors

FPS = 30.0


def labels(*runs):
    return np.array([lab for lab, n in runs for _ in range(n)], dtype="<U12")


def test_onsets_and_how_they_are_met():
    att = labels(("guard", 10), ("punch_left", 5), ("guard", 10), ("punch_right", 4), ("punch_left", 3), ("guard", 5))
    assert exchange.attack_onsets(att).tolist() == [10, 25]  # a punch run continued by the other hand is one attack
    assert exchange.meets(labels(("guard", 12), ("step_back", 10), ("guard", 20)), 10, FPS) == "moves"
    assert exchange.meets(labels(("guard", 40)), 10, FPS) == "guard"
    assert exchange.meets(labels(("guard", 14), ("punch_right", 10), ("guard", 20)), 10, FPS) == ""
    assert exchange.meets(labels(("guard", 14), ("step_forward", 10), ("guard", 20)), 10, FPS) == ""
    # a step back later than the 0.5 s window does not count
    assert exchange.meets(labels(("guard", 26), ("step_back", 10)), 10, FPS) == "guard"
    assert exchange.meets(labels(("guard", 20), ("punch_left", 10)), 10, FPS) == ""


def test_response_fraction_counts_only_attacks_within_reach():
    red = labels(("guard", 10), ("punch_left", 5), ("guard", 25), ("punch_right", 5), ("guard", 15))
    blue = labels(("guard", 12), ("step_back", 8), ("guard", 20), ("punch_left", 20))
    dist = np.full(len(red), 1.0)
    dist[40:] = 1.6  # the second attack is thrown from too far
    found = exchange.exchanges((red, blue), dist, FPS)
    stats = exchange.response_stats(found)
    assert stats["attacks"] == 3 and stats["within_reach"] == 1  # only red's first is thrown from 1.0 m
    by = {(e.attacker, e.onset): e for e in found}
    assert by[(0, 10)].within_reach and by[(0, 10)].met == "moves"
    assert not by[(0, 40)].within_reach and not by[(1, 40)].within_reach
    assert stats["response_frac"] == 1.0 and stats["met_by_moving"] == 1


def test_composed_exchanges_put_the_attack_at_reach_and_answer_it(tmp_path):
    attacker = _clip(tmp_path, "attacker", punch_at=45, frames=120)
    defender = _clip(tmp_path, "defender", frames=120)
    # the defender steps back once: the composer must choose the window where it does so
    # right after the attack's onset
    defender.labels[70:85] = "step_back"
    pairs = exchange.compose_exchanges([attacker, defender])
    assert pairs, "no exchange composed"
    for pair in pairs:
        dist, err = facing_errors(pair)
        assert 0.7 <= dist.min() and dist.max() <= 1.8 and err.max() < 60.0
        found = exchange.pair_exchanges(pair)
        attacker_index = 0 if pair.meta["exchange"]["attacker"] == "red" else 1
        first = next(e for e in found if e.attacker == attacker_index)
        assert first.within_reach and first.met == "moves"
        assert pair.meta["composed"] and pair.meta["method"].startswith("aip.motion.exchange")
    assert {p.meta["exchange"]["attacker"] for p in pairs} == {"red", "blue"}, "both roles attack"

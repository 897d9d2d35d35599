"""tools/boxer_mesh.py: the skinned boxer's mesh is closed, weighted, coloured, the size of its
geoms, and the file `make build` wrote is what the generator makes now (deterministic)."""

from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
spec = importlib.util.spec_from_file_location("boxer_mesh", REPO / "tools" / "boxer_mesh.py")
boxer_mesh = importlib.util.module_from_spec(spec)
sys.modules["boxer_mesh"] = boxer_mesh  # its dataclasses look their module up
spec.loader.exec_module(boxer_mesh)


@pytest.fixture(scope="module")
def made(tmp_path_factory):
    out = tmp_path_factory.mktemp("boxer_mesh") / "boxer_body.bin"
    t0 = time.perf_counter()
    assert boxer_mesh.main([str(boxer_mesh.DEFAULT_ARENA), "-o", str(out)]) == 0
    seconds = time.perf_counter() - t0
    blob = out.read_bytes()
    return {"blob": blob, "mesh": boxer_mesh.read_mesh(blob), "seconds": seconds,
            "char": boxer_mesh.load_character(boxer_mesh.DEFAULT_ARENA)}


def test_generation_is_quick_and_moderate(made):
    n = len(made["mesh"]["positions"])
    assert 2000 <= n <= 10000, f"{n} vertices"
    assert made["seconds"] < 30, f"{made['seconds']:.1f} s"


def test_the_built_file_is_what_the_generator_makes(made):
    built = boxer_mesh.DEFAULT_OUT
    assert built.exists(), f"{built} missing: make build writes it"
    assert built.read_bytes() == made["blob"], "boxer_body.bin differs from a fresh generation (not deterministic, or stale)"


def test_mesh_is_closed_and_consistently_wound(made):
    m = made["mesh"]
    v, t, n = m["positions"].astype(np.float64), m["triangles"].astype(np.int64), m["normals"]
    assert np.isfinite(v).all() and np.isfinite(n).all()
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-4)
    assert len(np.unique(t)) == len(v), "every vertex is used by a triangle"
    directed = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    assert len(np.unique(directed, axis=0)) == len(directed), "a directed edge used twice: inconsistent winding"
    undirected, uses = np.unique(np.sort(directed, axis=1), axis=0, return_counts=True)
    assert (uses == 2).all(), f"{(uses != 2).sum()} edges not shared by exactly two triangles"
    face = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    assert (np.linalg.norm(face, axis=1) > 0).all(), "degenerate triangles"
    outward = ((face * n[t].mean(axis=1)).sum(axis=1) > 0).mean()
    assert outward > 0.99, f"only {outward:.3f} of the triangles face along their normals"
    # Closed: the volume (divergence theorem) is that of a body, positive.
    volume = np.einsum("ij,ij->i", v[t[:, 0]], np.cross(v[t[:, 1]], v[t[:, 2]])).sum() / 6
    assert 0.04 < volume < 0.12, f"volume {volume:.3f} m^3"


def test_every_vertex_is_skinned(made):
    m = made["mesh"]
    w, b = m["weights"], m["bones"]
    assert np.isfinite(w).all() and (w >= 0).all()
    assert np.allclose(w.sum(axis=1), 1.0, atol=1e-5)
    assert ((w > 0).sum(axis=1) >= 1).all()
    assert (b < len(made["char"].bones)).all()
    names = [bone["name"] for bone in m["bone_list"]]
    assert names == made["char"].bones and [bone["parent"] for bone in m["bone_list"]] == made["char"].parents
    # Vertices on a glove follow the hand.
    glove = m["regions"] == boxer_mesh.GLOVE
    hands = {names.index("right_hand"), names.index("left_hand")}
    main_bone = b[np.arange(len(b)), w.argmax(axis=1)]
    assert np.isin(main_bone[glove], list(hands)).mean() > 0.95


def test_bounding_box_matches_the_geoms(made):
    char, v = made["char"], made["mesh"]["positions"]
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for s in char.shapes:
        if s.geom in ("neck", "nose"):
            continue
        if s.kind == "box":
            corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]) * (s.half + 0.01)
            pts = s.a + corners @ s.rot.T
        else:
            pts = np.array([s.a, s.a if s.b is None else s.b])
            pts = np.concatenate([pts - s.r, pts + s.r])
        lo, hi = np.minimum(lo, pts.min(axis=0)), np.maximum(hi, pts.max(axis=0))
    assert np.abs(v.min(axis=0) - lo).max() < 0.02, (v.min(axis=0), lo)
    assert np.abs(v.max(axis=0) - hi).max() < 0.02, (v.max(axis=0), hi)


def test_regions_cover_gloves_trunks_boots_skin_and_head_guard(made):
    counts = np.bincount(made["mesh"]["regions"], minlength=len(boxer_mesh.REGIONS))
    assert (counts > 100).all(), dict(zip([r[0] for r in boxer_mesh.REGIONS], counts.tolist()))
    assert [r[0] for r in made["mesh"]["region_list"]] == [r[0] for r in boxer_mesh.REGIONS]


def test_bad_cell_refused():
    with pytest.raises(SystemExit):
        boxer_mesh.main(["--cell-m", "0.5", "-o", "/dev/null"])

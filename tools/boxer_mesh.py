#!/usr/bin/env python3
"""Generates the skinned boxer body that AIPArena draws: one continuous mesh of one fighter's geoms.

    python tools/boxer_mesh.py [ARENA_XML] [-o OUT] [--cell-m 0.02]

How (docs/godot_runtime.md, "The body view"):
  1. Pose one fighter of the arena in the bind pose (the model's zero pose with the arms lowered
     away from the sides: the stand keyframe holds the gloves at the chin, where a union would
     weld glove to head).
  2. A signed distance field: per body the smooth union of its own geoms (plus a neck and a nose,
     drawn only), each body smoothly joined to its parent only, bodies otherwise in a hard union,
     so that siblings (the thighs) and distant parts never grow a web between them.
  3. Surface nets on a regular grid (our own, numpy), vertices pulled onto the zero level,
     normals from the field's gradient.
  4. Skinning weights to the fighter's bodies (bones): from each body's own distance, over the
     nearest body and its tree neighbours, top 4, summing to 1; a colour region per vertex
     (skin, trunks, gloves, boots, head guard) whose colour the runtime takes from the fighter's
     MuJoCo materials.

The output is a small binary file read by godot_plugin/src/core/body_mesh.cpp (format there and
in write_mesh below). Deterministic: the same arena gives the same bytes.
"""

from __future__ import annotations

import argparse
import struct
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

TOP = Path(__file__).resolve().parent.parent
DEFAULT_ARENA = TOP / "demo_project/addons/aip/models/arena.xml"
DEFAULT_OUT = TOP / "demo_project/addons/aip/models/boxer_body.bin"

MAGIC = b"AIPBODY\0"
VERSION = 1

# Colour regions: (name, the fighter's geom whose MuJoCo material gives the colour, brightness).
REGIONS = [("skin", "torso", 1.0), ("trunks", "pelvis", 1.0), ("glove", "right_glove", 1.0),
           ("boot", "right_foot", 1.0), ("head_guard", "pelvis", 0.75)]
SKIN, TRUNKS, GLOVE, BOOT, HEAD_GUARD = range(len(REGIONS))

# Bind pose: hinge angles (rad) by unprefixed joint name; every other hinge at 0.
BIND_POSE = {"right_shoulder_x": -0.35, "left_shoulder_x": 0.35, "right_elbow": 0.35, "left_elbow": 0.35}

SMOOTH_OWN_M = 0.03     # smooth-minimum width between the geoms of one body
SMOOTH_JOINT_M = 0.05   # ... between a body and its parent (the joint's fillet)
WEIGHT_FALLOFF_M = 0.025  # a bone's weight falls by e for every this much further its body is
MAX_BONES = 4


@dataclass
class Shape:
    """One SDF primitive in world coordinates: a capsule (a, b, r), sphere (a, r) or box."""

    kind: str
    body: int  # index into the fighter's bone list
    geom: str  # unprefixed geom name ("" for drawn-only shapes)
    a: np.ndarray
    b: np.ndarray | None = None
    r: float = 0.0
    rot: np.ndarray | None = None  # box: world-from-local rotation
    half: np.ndarray | None = None

    def distance(self, p: np.ndarray) -> np.ndarray:
        if self.kind == "capsule":
            ab = self.b - self.a
            t = np.clip(((p - self.a) @ ab) / float(ab @ ab), 0.0, 1.0)
            return np.linalg.norm(p - (self.a + t[:, None] * ab), axis=1) - self.r
        if self.kind == "sphere":
            return np.linalg.norm(p - self.a, axis=1) - self.r
        q = np.abs((p - self.a) @ self.rot) - self.half  # box, in its own frame
        outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
        return outside + np.minimum(q.max(axis=1), 0.0) - 0.01  # 1 cm rounded edges


@dataclass
class Character:
    bones: list[str]            # unprefixed body names, the fighter's aip:bodies order
    parents: list[int]          # parent bone index, -1 for the root
    bind_pos: np.ndarray        # (n, 3) body world positions in the bind pose (MuJoCo frame)
    bind_mat: np.ndarray        # (n, 9) body world rotations, row-major
    shapes: list[Shape] = field(default_factory=list)


def smin(a: np.ndarray, b: np.ndarray, k: float) -> np.ndarray:
    """Polynomial smooth minimum (width k)."""
    h = np.maximum(k - np.abs(a - b), 0.0) / k
    return np.minimum(a, b) - h * h * k * 0.25


def custom_text(model: mujoco.MjModel, key: str, path: Path) -> str:
    for i in range(model.ntext):
        if mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TEXT, i) == key:
            adr = model.text_adr[i]
            return bytes(model.text_data[adr:adr + model.text_size[i] - 1]).decode()
    raise SystemExit(f"{path}: custom text '{key}' missing (expected the arena model of trainer/aip/character.py)")


def load_character(path: Path) -> Character:
    model = mujoco.MjModel.from_xml_path(str(path))
    fighter = custom_text(model, "aip:fighters", path).split()[0]
    bones = custom_text(model, "aip:bodies", path).split()
    ids = []
    for name in bones:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"{fighter}/{name}")
        if i < 0:
            raise SystemExit(f"{path}: body '{fighter}/{name}' (aip:bodies) missing")
        ids.append(i)
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, custom_text(model, "aip:stand_key", path))
    root_adr = model.jnt_qposadr[model.body_jntadr[ids[0]]]
    data.qpos[:] = model.qpos0
    if key >= 0:  # the root where the stand keyframe puts it
        data.qpos[root_adr:root_adr + 7] = model.key_qpos[key][root_adr:root_adr + 7]
    for joint, angle in BIND_POSE.items():
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{fighter}/{joint}")
        if j < 0:
            raise SystemExit(f"{path}: joint '{fighter}/{joint}' (tools/boxer_mesh.py BIND_POSE) missing")
        data.qpos[model.jnt_qposadr[j]] = angle
    mujoco.mj_kinematics(model, data)

    index = {body: k for k, body in enumerate(ids)}
    parents = [index.get(int(model.body_parentid[i]), -1) for i in ids]
    char = Character(bones, parents, data.xpos[ids].copy(), data.xmat[ids].copy())
    for g in range(model.ngeom):
        body = index.get(int(model.geom_bodyid[g]))
        if body is None or model.geom_group[g] > 2:
            continue
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        name = name.split("/", 1)[-1]
        pos, rot, size = data.geom_xpos[g].copy(), data.geom_xmat[g].reshape(3, 3).copy(), model.geom_size[g]
        kind = model.geom_type[g]
        if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
            axis = rot[:, 2] * size[1]
            char.shapes.append(Shape("capsule", body, name, pos - axis, pos + axis, float(size[0])))
        elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
            char.shapes.append(Shape("sphere", body, name, pos, r=float(size[0])))
        elif kind == mujoco.mjtGeom.mjGEOM_BOX:
            char.shapes.append(Shape("box", body, name, pos, rot=rot, half=size.copy() - 0.01))
        else:
            raise SystemExit(f"{path}: geom '{name}' has type {int(kind)}: the body mesh takes capsules, spheres and boxes")
    # Drawn only: a neck from the torso's top into the head, and a nose that shows where it faces.
    head = bones.index("head")
    h_pos, h_rot = char.bind_pos[head], char.bind_mat[head].reshape(3, 3)
    skull = next(s for s in char.shapes if s.body == head and s.kind == "sphere")
    char.shapes.append(Shape("capsule", head, "neck", h_pos + h_rot @ [0, 0, -0.07], skull.a, 0.05))
    char.shapes.append(Shape("sphere", head, "nose", skull.a + h_rot @ [skull.r * 0.95, 0, -0.01], r=0.022))
    return char


def body_distances(char: Character, p: np.ndarray) -> np.ndarray:
    """(len(p), bones): each body's own distance, the smooth union of its shapes."""
    out = np.full((len(p), len(char.bones)), np.inf)
    for s in char.shapes:
        d = s.distance(p)
        col = out[:, s.body]
        out[:, s.body] = d if np.isinf(col).all() else smin(col, d, SMOOTH_OWN_M)
    return out


def field_value(char: Character, p: np.ndarray) -> np.ndarray:
    """The body's signed distance (approximately metres, negative inside)."""
    d = body_distances(char, p)
    best = np.full(len(p), np.inf)
    for b, parent in enumerate(char.parents):
        joined = d[:, b] if parent < 0 else smin(d[:, b], d[:, parent], SMOOTH_JOINT_M)
        best = np.minimum(best, joined)
    return best


def gradient(char: Character, p: np.ndarray, eps: float = 1e-4) -> np.ndarray:
    g = np.empty_like(p)
    for axis in range(3):
        e = np.zeros(3)
        e[axis] = eps
        g[:, axis] = (field_value(char, p + e) - field_value(char, p - e)) / (2 * eps)
    return g


def surface_nets(char: Character, cell_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) and triangles (t, 3, counter-clockwise seen from outside) of the zero level."""
    lo = np.min([s.a for s in char.shapes], axis=0) - 0.25
    hi = np.max([s.a for s in char.shapes], axis=0) + 0.25
    shape = np.ceil((hi - lo) / cell_m).astype(int) + 1
    axes = [lo[i] + cell_m * np.arange(shape[i]) for i in range(3)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    f = field_value(char, grid).reshape(shape)
    inside = f < 0

    # One vertex per cell whose corners disagree: the mean of its edges' zero crossings.
    nc = shape - 1
    corners = [(i, j, k) for i in (0, 1) for j in (0, 1) for k in (0, 1)]
    c_in = np.stack([inside[i:i + nc[0], j:j + nc[1], k:k + nc[2]] for i, j, k in corners], axis=-1)
    active = c_in.any(-1) & ~c_in.all(-1)
    cells = np.argwhere(active)
    cell_id = -np.ones(nc, dtype=np.int64)
    cell_id[tuple(cells.T)] = np.arange(len(cells))
    fc = np.stack([f[i:i + nc[0], j:j + nc[1], k:k + nc[2]][active] for i, j, k in corners], axis=-1)
    acc = np.zeros((len(cells), 3))
    cnt = np.zeros(len(cells))
    for u, (i0, j0, k0) in enumerate(corners):
        for v, (i1, j1, k1) in enumerate(corners):
            if v <= u or abs(i0 - i1) + abs(j0 - j1) + abs(k0 - k1) != 1:
                continue
            a, b = fc[:, u], fc[:, v]
            cross = (a < 0) != (b < 0)
            t = np.where(cross, a / np.where(cross, a - b, 1.0), 0.0)
            pa, pb = np.array([i0, j0, k0], float), np.array([i1, j1, k1], float)
            acc += cross[:, None] * (pa + t[:, None] * (pb - pa))
            cnt += cross
    verts = lo + cell_m * (cells + acc / cnt[:, None])

    # One quad per grid edge whose ends disagree, joining the four cells around that edge.
    quads = []
    for axis in range(3):
        o1, o2 = [a for a in range(3) if a != axis]
        sl0 = [slice(1, -1)] * 3
        sl1 = list(sl0)
        sl0[axis] = slice(0, -1)
        sl1[axis] = slice(1, None)
        a, b = inside[tuple(sl0)], inside[tuple(sl1)]
        flip = a & ~b  # inside to outside along +axis
        for mask, out_along in ((flip, True), (b & ~a, False)):
            e = np.argwhere(mask)
            e[:, o1] += 1
            e[:, o2] += 1
            ring = []
            for d1, d2 in ((-1, -1), (0, -1), (0, 0), (-1, 0)):
                c = e.copy()
                c[:, o1] += d1
                c[:, o2] += d2
                ring.append(cell_id[tuple(c.T)])
            ring = np.stack(ring, axis=1)
            # (o1, o2, axis) is right-handed for axis 0 and 2 with this ring order; flip otherwise.
            if out_along != (axis != 1):
                ring = ring[:, ::-1]
            quads.append(ring)
    quads = np.concatenate(quads)
    # Split each quad along its shorter diagonal.
    d02 = np.linalg.norm(verts[quads[:, 0]] - verts[quads[:, 2]], axis=1)
    d13 = np.linalg.norm(verts[quads[:, 1]] - verts[quads[:, 3]], axis=1)
    short02 = (d02 <= d13)[:, None]
    tris = np.where(short02, quads[:, [0, 1, 2]], quads[:, [0, 1, 3]])
    tris2 = np.where(short02, quads[:, [0, 2, 3]], quads[:, [1, 2, 3]])
    return verts, np.concatenate([tris, tris2])


def project(char: Character, verts: np.ndarray, steps: int = 3) -> np.ndarray:
    """Newton steps onto the zero level along the gradient."""
    p = verts.copy()
    for _ in range(steps):
        g = gradient(char, p)
        p -= (field_value(char, p) / np.maximum((g * g).sum(1), 1e-12))[:, None] * g
    return p


def skin_weights(char: Character, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n, 4) bone indices and weights, each row summing to 1."""
    d = body_distances(char, p)
    nearest = d.argmin(axis=1)
    n_bones = len(char.bones)
    near = np.eye(n_bones, dtype=bool)
    for b, parent in enumerate(char.parents):
        if parent >= 0:
            near[b, parent] = near[parent, b] = True
    w = np.where(near[nearest], np.exp(-(d - d.min(axis=1, keepdims=True)) / WEIGHT_FALLOFF_M), 0.0)
    order = np.argsort(-w, axis=1, kind="stable")[:, :MAX_BONES]
    top = np.take_along_axis(w, order, axis=1)
    top[top < 0.02 * top[:, :1]] = 0.0
    top /= top.sum(axis=1, keepdims=True)
    return np.where(top > 0, order, 0).astype(np.uint16), top.astype(np.float32)


def regions(char: Character, p: np.ndarray) -> np.ndarray:
    """The colour region of each vertex, from its nearest shape and where it sits on it."""
    dist = np.stack([s.distance(p) for s in char.shapes], axis=1)
    nearest = [char.shapes[i] for i in dist.argmin(axis=1)]
    bone = {name: k for k, name in enumerate(char.bones)}
    out = np.full(len(p), SKIN, dtype=np.uint8)
    for k, s in enumerate(nearest):
        local = (p[k] - char.bind_pos[s.body]) @ char.bind_mat[s.body].reshape(3, 3)  # body frame
        name = char.bones[s.body]
        if s.geom.endswith("glove"):
            out[k] = GLOVE
        elif s.body in (bone["right_foot"], bone["left_foot"]) or (name.endswith("shin") and local[2] < -0.27):
            out[k] = BOOT
        elif name == "pelvis" or (name.endswith("thigh") and local[2] > -0.17) or (s.geom == "torso" and local[2] < 0.12):
            out[k] = TRUNKS
        elif s.geom == "head":
            v = (p[k] - s.a) @ char.bind_mat[s.body].reshape(3, 3)
            v /= np.linalg.norm(v)
            face = v[0] > 0.45 and -0.75 < v[2] < 0.5 and abs(v[1]) < 0.75
            out[k] = SKIN if face else HEAD_GUARD
    return out


def build(arena: Path, cell_m: float) -> dict:
    char = load_character(arena)
    verts, tris = surface_nets(char, cell_m)
    verts = project(char, verts)
    normals = gradient(char, verts)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    bones, weights = skin_weights(char, verts)
    return {"char": char, "positions": verts.astype(np.float32), "normals": normals.astype(np.float32),
            "bones": bones, "weights": weights, "regions": regions(char, verts), "triangles": tris.astype(np.uint32)}


def write_mesh(mesh: dict, path: Path) -> bytes:
    """Little-endian: magic, version, counts (bones, vertices, triangles, regions); per bone its
    name, parent and bind pose (world position, row-major rotation, float64, MuJoCo frame); per
    region its name, colour geom and brightness; then the arrays: positions and normals (float32 x3),
    bones (uint16 x4), weights (float32 x4), regions (uint8), triangles (uint32 x3)."""
    char = mesh["char"]

    def text(s: str) -> bytes:
        raw = s.encode()
        return struct.pack("<H", len(raw)) + raw

    out = [MAGIC, struct.pack("<5I", VERSION, len(char.bones), len(mesh["positions"]), len(mesh["triangles"]), len(REGIONS))]
    for k, name in enumerate(char.bones):
        out += [text(name), struct.pack("<i", char.parents[k]), char.bind_pos[k].astype("<f8").tobytes(),
                char.bind_mat[k].astype("<f8").tobytes()]
    for name, geom, brightness in REGIONS:
        out += [text(name), text(geom), struct.pack("<f", brightness)]
    for key, dtype in (("positions", "<f4"), ("normals", "<f4"), ("bones", "<u2"), ("weights", "<f4"),
                       ("regions", "u1"), ("triangles", "<u4")):
        out.append(np.ascontiguousarray(mesh[key], dtype=dtype).tobytes())
    blob = b"".join(out)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_bytes(blob)
    tmp.replace(path)
    return blob


def read_mesh(blob: bytes) -> dict:
    """The arrays and bones of a file write_mesh wrote (for tests and tools)."""
    if blob[:8] != MAGIC:
        raise ValueError("not a body mesh (no AIPBODY header)")
    version, n_bones, n_vertices, n_triangles, n_regions = struct.unpack_from("<5I", blob, 8)
    pos = 28

    def text() -> str:
        nonlocal pos
        (n,) = struct.unpack_from("<H", blob, pos)
        pos += 2 + n
        return blob[pos - n:pos].decode()

    bones = []
    for _ in range(n_bones):
        name = text()
        (parent,) = struct.unpack_from("<i", blob, pos)
        bind = np.frombuffer(blob, "<f8", 12, pos + 4)
        pos += 4 + 96
        bones.append({"name": name, "parent": parent, "pos": bind[:3], "mat": bind[3:]})
    regions = []
    for _ in range(n_regions):
        name, geom = text(), text()
        regions.append((name, geom, struct.unpack_from("<f", blob, pos)[0]))
        pos += 4
    out = {"version": version, "bone_list": bones, "region_list": regions}
    for key, dtype, width, count in (("positions", "<f4", 3, n_vertices), ("normals", "<f4", 3, n_vertices),
                                     ("bones", "<u2", 4, n_vertices), ("weights", "<f4", 4, n_vertices),
                                     ("regions", "u1", 1, n_vertices), ("triangles", "<u4", 3, n_triangles)):
        a = np.frombuffer(blob, dtype, width * count, pos)
        pos += a.nbytes
        out[key] = a.reshape(count, width) if width > 1 else a
    if pos != len(blob):
        raise ValueError(f"{len(blob) - pos} bytes after the triangles")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("arena", nargs="?", type=Path, default=DEFAULT_ARENA, help="arena MJCF")
    parser.add_argument("-o", "--out", type=Path, default=DEFAULT_OUT, help="output file")
    parser.add_argument("--cell-m", type=float, default=0.02, help="grid cell of the surface nets (m)")
    args = parser.parse_args(argv)
    if not 0.005 <= args.cell_m <= 0.05:
        parser.error(f"--cell-m {args.cell_m}: expected 0.005 to 0.05 m")
    t0 = time.perf_counter()
    mesh = build(args.arena, args.cell_m)
    blob = write_mesh(mesh, args.out)
    print(f"boxer_mesh: {args.out} ({len(mesh['positions'])} vertices, {len(mesh['triangles'])} triangles, "
          f"{len(blob) // 1024} KiB) in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())

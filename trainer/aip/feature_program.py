"""Feature functions in the exporter's form: a handful of large operations, built from a symbolic
description of each feature (aip.features and aip.tracker.features define the features; this
module only changes how they are computed).

At batch 1 an ONNX graph pays per operation rather than per multiply (on ONNX Runtime about a
microsecond each on this machine, and a Gather of many indices ten times more than GatherElements:
docs/policy_format.md "The graph"), so every feature is written as a sum of products of factors,
where a factor is

    a raw value                     (a joint angle, a body position coordinate)
    a polynomial in the raw values  (a rotation entry is quadratic in the quaternion, a world
                                     angular velocity cubic, a key body minus the root linear)
    a unit pair's component         (px, py) / |(px, py)| of two polynomials: a heading's cos
                                     and sin from the forward axis's (fx, fy)

and the program computes, from the raw vector (inputs flattened and concatenated, a 1 last):

    m       products of up to 4 raw values: the polynomials' monomials          GatherElements,
                                                                                ReduceProd
    v       m @ poly + poly_bias: the polynomial factors (the unit pairs first)  Gemm
    u       v's pairs normalised (only the first ones are used)                 LpNormalization
    out     sum over k of the product over l of [raw | v | u][terms[o, k, l]]    Concat,
                                                                                GatherElements,
                                                                                ReduceProd, ReduceSum

(an output that is a plain raw value is one product of one factor, padded with the raw 1s). The constants are built once,
in numpy, when a program is compiled; nothing of the symbolic side is traced into a graph.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import torch
from torch import nn

MAX_DEGREE = 4  # monomials of the first stage (a world angular velocity is cubic)

# A polynomial: {sorted tuple of raw indices (the monomial, () the constant): coefficient}.
Poly = dict
# A sum of products: {sorted tuple of factors: coefficient}; a factor is ("raw", i), ("poly", key)
# or ("unit", ((key_x, key_y), component)), key a polynomial frozen as a sorted tuple of its items.
Sop = dict


def var(i: int) -> Poly:
    return {(int(i),): 1.0}


def const(c: float) -> Poly:
    return {(): float(c)} if c else {}


def _add(*ds: dict, signs=None) -> dict:
    """Sum of dicts of coefficients (polynomials or sums of products alike), zeros dropped."""
    out: dict = defaultdict(float)
    for k, d in enumerate(ds):
        sign = 1.0 if signs is None else signs[k]
        for key, c in d.items():
            out[key] += sign * c
    return {key: c for key, c in out.items() if c != 0.0}


def _mul(a: dict, b: dict) -> dict:
    """Product of two such dicts: keys (tuples of factors) concatenate, in sorted order."""
    out: dict = defaultdict(float)
    for ka, ca in a.items():
        for kb, cb in b.items():
            out[tuple(sorted(ka + kb))] += ca * cb
    return {key: c for key, c in out.items() if c != 0.0}


padd, pmul = _add, _mul


def psub(a: Poly, b: Poly) -> Poly:
    return padd(a, b, signs=(1.0, -1.0))


def pscale(a: Poly, k: float) -> Poly:
    return {m: c * k for m, c in a.items() if c * k != 0.0}


def _key(p: Poly) -> tuple:
    return tuple(sorted(p.items()))


def factor(p: Poly) -> Sop:
    """The polynomial p as a sum of products: a constant, a raw value or one polynomial factor
    (scaled so that its first coefficient is 1: p and -p, 2p share a factor)."""
    p = {m: c for m, c in p.items() if c != 0.0}
    if not p:
        return {}
    if set(p) == {()}:
        return {(): p[()]}
    if len(p) == 1:
        (mono, c), = p.items()
        if len(mono) == 1:
            return {(("raw", mono[0]),): c}
    lead = _key(p)[0][1]
    return {(("poly", _key(pscale(p, 1.0 / lead))),): lead}


sadd, smul = _add, _mul


def ssub(a: Sop, b: Sop) -> Sop:
    return sadd(a, b, signs=(1.0, -1.0))


class FeatureProgram(nn.Module):
    """Sums of products (one per output) compiled into the stages of the module doc.

    outputs: one Sop per output entry, over a raw vector of n_raw entries whose entry `one` is 1;
    the module returns the outputs (..., len(outputs)) in that order."""

    def __init__(self, outputs: list[Sop], n_raw: int, one: int):
        super().__init__()

        # v: the unit pairs' polynomials first, then the polynomial factors (a term's coefficient
        # folded into one of them)
        pairs = {}
        for s in outputs:
            for prod in s:
                for kind, what in prod:
                    if kind == "unit":
                        pairs.setdefault(what[0], len(pairs))
        polys: dict = {}

        def poly_column(p: Poly) -> tuple:
            polys.setdefault(_key(p), 2 * len(pairs) + len(polys))
            return ("poly", _key(p))

        uses: dict = defaultdict(int)  # how many terms each polynomial factor appears in
        for s in outputs:
            for prod in s:
                for kind, what in prod:
                    if kind == "poly":
                        uses[what] += 1
        programs = []
        for s in outputs:
            terms = []
            for prod, c in sorted(s.items()):
                factors = list(prod)
                # the coefficient scales a polynomial factor (one whose scaled copy exists, else the
                # most used one: a few copies serve many terms), or becomes a constant factor
                cands = [i for i, f in enumerate(factors) if f[0] == "poly"]
                if c != 1.0 and not cands:
                    factors.append(("poly", _key(const(c))))
                elif c != 1.0:
                    scaled = {i: _key(pscale(dict(factors[i][1]), c)) for i in cands}
                    at = max(cands, key=lambda i: (scaled[i] in polys, uses[factors[i][1]]))
                    factors[at] = ("poly", scaled[at])
                for f in factors:
                    if f[0] == "poly":
                        poly_column(dict(f[1]))
                terms.append(factors)
            programs.append(terms)
        # unused factors are the raw vector's 1, unused terms its 1 times a zero column
        depth = max(len(terms) for terms in programs)
        width = max(len(t) for terms in programs for t in terms)
        zero = poly_column({}) if any(len(terms) < depth for terms in programs) else None
        columns = [{} for _ in range(2 * len(pairs) + len(polys) + len(polys) % 2)]  # even: v is normalised in pairs
        for (kx, ky), i in pairs.items():
            columns[2 * i], columns[2 * i + 1] = dict(kx), dict(ky)
        for key, i in polys.items():
            columns[i] = dict(key)
        monomials = sorted({m for p in columns for m in p if m}, key=lambda m: (len(m), m))
        if any(len(m) > MAX_DEGREE for m in monomials):
            raise ValueError(f"a monomial of degree > {MAX_DEGREE}")
        at = {m: i for i, m in enumerate(monomials)}
        poly = np.zeros((len(monomials), len(columns)))
        poly_bias = np.zeros(len(columns))
        for j, p in enumerate(columns):
            for m, c in p.items():
                if m:
                    poly[at[m], j] += c
                else:
                    poly_bias[j] += c

        def where(f) -> int:  # in [raw | v | u]
            kind, what = f
            if kind == "raw":
                return int(what)
            if kind == "poly":
                return n_raw + polys[what]
            return n_raw + len(columns) + 2 * pairs[what[0]] + what[1]

        terms_idx = np.full((len(programs), depth, width), one, dtype=np.int64)
        for o, terms in enumerate(programs):
            for k in range(depth):
                if k < len(terms):
                    terms_idx[o, k, : len(terms[k])] = [where(f) for f in terms[k]]
                else:
                    terms_idx[o, k, 0] = where(zero)
        first = np.full((len(monomials), MAX_DEGREE), one, dtype=np.int64)
        for i, m in enumerate(monomials):
            first[i, : len(m)] = m

        self.register_buffer("monomials", torch.from_numpy(first))
        self.register_buffer("poly", torch.from_numpy(poly).float())
        self.register_buffer("poly_bias", torch.from_numpy(poly_bias).float())
        self.register_buffer("terms", torch.from_numpy(terms_idx))

    def forward(self, raw: torch.Tensor) -> torch.Tensor:
        m = take(raw, self.monomials).prod(-1)
        v = torch.matmul(m, self.poly.to(raw)) + self.poly_bias.to(raw)
        u = UnitPairs.apply(v.unflatten(-1, (-1, 2))).flatten(-2)
        return take(torch.cat([raw, v, u], dim=-1), self.terms).prod(-1).sum(-1)

    def sizes(self) -> dict[str, int]:
        """Sizes of the stages (for docs and the bench)."""
        return {"monomials": self.monomials.shape[0], "factors": self.poly.shape[1], "outputs": self.terms.shape[0],
                "terms": self.terms.shape[1], "width": self.terms.shape[2]}


class UnitPairs(torch.autograd.Function):
    """x / |x| over the last axis (0 where x is 0), exported as one ONNX LpNormalization."""

    @staticmethod
    def forward(ctx, x: torch.Tensor) -> torch.Tensor:
        norm = torch.sqrt((x * x).sum(-1, keepdim=True))
        return torch.where(norm > 0, x / torch.where(norm > 0, norm, torch.ones_like(norm)), torch.zeros_like(x))

    @staticmethod
    def symbolic(g, x):
        return g.op("LpNormalization", x, axis_i=-1, p_i=2)


def take(x: torch.Tensor, index: torch.Tensor) -> torch.Tensor:
    """x[..., index] (any index shape) as one element-wise gather (torch.gather, ONNX
    GatherElements: at batch 1 it costs a tenth of an ONNX Gather of many indices)."""
    flat = index.reshape(-1)
    out = torch.gather(x, -1, flat.expand(x.shape[:-1] + flat.shape))
    return out if index.dim() == 1 else out.reshape(x.shape[:-1] + index.shape)


# ---------------------------------------------------------------------------------------------
# Geometry on sums of products (wxyz quaternions, the conventions of aip.features)
# ---------------------------------------------------------------------------------------------


def quat_rotation(q: tuple[int, int, int, int]) -> list[list[Poly]]:
    """R (3 x 3 polynomials) of the unit quaternion at raw indices q = (w, x, y, z); column j is
    local axis j (aip.features.quat_to_mat)."""
    w, x, y, z = (var(i) for i in q)

    def two(a, b):
        return pscale(pmul(a, b), 2.0)

    one = const(1.0)
    return [
        [psub(one, padd(two(y, y), two(z, z))), psub(two(x, y), two(w, z)), padd(two(x, z), two(w, y))],
        [padd(two(x, y), two(w, z)), psub(one, padd(two(x, x), two(z, z))), psub(two(y, z), two(w, x))],
        [psub(two(x, z), two(w, y)), padd(two(y, z), two(w, x)), psub(one, padd(two(x, x), two(y, y)))],
    ]


def heading(rot: list[list[Poly]]) -> tuple[Sop, Sop]:
    """(cos, sin) of the yaw of the forward axis (column 0 of rot): (fx, fy) / |(fx, fy)|, the
    unit pair of fx = R00, fy = R10 (aip.features.heading_mat)."""
    pair = (_key(rot[0][0]), _key(rot[1][0]))
    return {(("unit", (pair, 0)),): 1.0}, {(("unit", (pair, 1)),): 1.0}


def turn(frame: tuple[Sop, Sop], u: list[Sop]) -> list[Sop]:
    """A world vector u (3 sums of products) in the heading frame (c, s): [[c, s, 0], [-s, c, 0],
    [0, 0, 1]] u."""
    c, s = frame
    return [sadd(smul(c, u[0]), smul(s, u[1])), ssub(smul(c, u[1]), smul(s, u[0])), u[2]]


def vec(ps: list[Poly]) -> list[Sop]:
    return [factor(p) for p in ps]


def mat_vec(rot: list[list[Poly]], u: list[Poly]) -> list[Poly]:
    return [padd(*(pmul(rot[i][j], u[j]) for j in range(3))) for i in range(3)]

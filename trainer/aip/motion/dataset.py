"""The single-actor and interaction datasets: built from a manifest into a cache, loaded by the
trainer.

A build is atomic: written to a temporary folder beside the cache, then swapped in, so that a
failing build leaves the previous cache whole.

Cache layout (default ~/.cache/aip/data, or $AIP_DATA_DIR):
    index.json              sets, clip files and weights, manifest hash, inputs hash
    single/<name>.npz       MotionClip files
    pair/<name>.npz         PairClip files
    report.txt, report.json the quality report
    single_contact_sheet.png, pair_contact_sheet.png
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from aip.motion import bvh, deepmimic, exchange, labels, quality
from aip.motion.clip import ClipError, MotionClip, PairClip
from aip.motion.compose import ComposeConfig, compose_pairs
from aip.motion.retarget import RetargetConfig, retarget, retarget_pair
from aip.motion.skeleton import MotionImportError, SkeletonMotion

REPO_ROOT = Path(__file__).resolve().parents[3]
DEFAULT_MANIFEST = REPO_ROOT / "trainer" / "configs" / "data" / "manifest.toml"
DEFAULT_MOCAP_DIR = REPO_ROOT.parent / "shared" / "mocap"
INDEX_FORMAT = "aip.dataset_index/1"
MOTION_CODE = Path(__file__).resolve().parent

SINGLE_KEYS = {"name", "file", "format", "skeleton", "character", "start_s", "end_s", "weight",
               "licence", "attribution", "enabled", "compose", "mirror", "units", "up"}  # fmt: skip
PAIR_KEYS = {"name", "red", "blue", "start_s", "end_s", "weight", "licence", "attribution", "enabled"}
SOURCE_KEYS = {"file", "format", "skeleton", "character", "units", "up"}


class ManifestError(ValueError):
    """A manifest entry that is not what the format says (names the entry and the key)."""


def default_cache_dir() -> Path:
    return Path(os.environ.get("AIP_DATA_DIR", Path.home() / ".cache" / "aip" / "data"))


# ---------------------------------------------------------------------------------------------
# Manifest
# ---------------------------------------------------------------------------------------------


@dataclass
class Manifest:
    path: Path
    fps: float
    single: list[dict]
    pairs: list[dict]
    compose: ComposeConfig | None
    compose_weight: float
    compose_sources: list[str] | None
    digest: str = ""


def inputs_digest(manifest: Manifest, mocap_dir: str | Path) -> str:
    """Hash of everything a build reads: the manifest, each source file it names, the importer's
    code and the boxer model. A cache whose index holds another hash is stale."""
    h = hashlib.sha256(manifest.path.read_bytes())
    sources = list(manifest.single) + [e[r] for e in manifest.pairs for r in ("red", "blue")]
    for entry in sources:
        for key in ("file", "character"):
            path = Path(mocap_dir) / entry[key] if key in entry else None
            if path is not None and path.is_file():
                h.update(entry[key].encode() + b"\0" + path.read_bytes())
    code = sorted(MOTION_CODE.glob("*.py")) + [MOTION_CODE.parent / "character.py", MOTION_CODE.parent / "names.py"]
    for path in code:
        h.update(path.name.encode() + b"\0" + path.read_bytes())
    from aip import character

    h.update(character.boxer_xml().encode())
    return h.hexdigest()[:16]


def is_current(manifest_path: str | Path = DEFAULT_MANIFEST, mocap_dir: str | Path = DEFAULT_MOCAP_DIR,
               cache_dir: str | Path | None = None) -> bool:
    """Whether the cache was built from these inputs (`build --if-stale` skips the build then)."""
    cache = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    try:
        index = json.loads((cache / "index.json").read_text())
    except (OSError, ValueError):
        return False
    if index.get("format") != INDEX_FORMAT or index.get("skipped"):
        return False
    return index.get("inputs_sha256_16") == inputs_digest(load_manifest(manifest_path), mocap_dir)


def _check_keys(where: str, entry: dict, valid: set[str], required: tuple[str, ...]) -> None:
    unknown = sorted(set(entry) - valid)
    if unknown:
        raise ManifestError(f"{where}: unknown keys {unknown}; valid: {', '.join(sorted(valid))}")
    missing = [k for k in required if k not in entry]
    if missing:
        raise ManifestError(f"{where}: missing keys {missing}")


def load_manifest(path: str | Path) -> Manifest:
    path = Path(path)
    try:
        raw = path.read_bytes()
        doc = tomllib.loads(raw.decode())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise ManifestError(f"{path}: {e}") from e
    _check_keys(str(path), doc, {"settings", "compose", "single", "pair"}, ("single",))
    fps = float(doc.get("settings", {}).get("fps", 30.0))
    single = []
    for i, entry in enumerate(doc["single"]):
        _check_keys(f"{path}: [[single]] #{i + 1} ({entry.get('name', '?')})", entry, SINGLE_KEYS, ("name", "file", "format"))
        single.append(entry)
    names_seen = [e["name"] for e in single]
    dupes = sorted({n for n in names_seen if names_seen.count(n) > 1})
    if dupes:
        raise ManifestError(f"{path}: clip names used twice: {dupes}")
    pairs = []
    for i, entry in enumerate(doc.get("pair", [])):
        where = f"{path}: [[pair]] #{i + 1} ({entry.get('name', '?')})"
        _check_keys(where, entry, PAIR_KEYS, ("name", "red", "blue"))
        for role in ("red", "blue"):
            _check_keys(f"{where} {role}", entry[role], SOURCE_KEYS, ("file", "format"))
        pairs.append(entry)
    comp = dict(doc.get("compose", {}))
    enabled = comp.pop("enabled", True)
    weight = float(comp.pop("weight", 1.0))
    sources = comp.pop("sources", None)
    try:
        compose = ComposeConfig(**comp) if enabled else None
    except TypeError as e:
        raise ManifestError(f"{path}: [compose]: {e}; valid: {', '.join(ComposeConfig.__dataclass_fields__)}") from None
    return Manifest(path, fps, single, pairs, compose, weight, sources, hashlib.sha256(raw).hexdigest()[:16])


def _load_source(entry: dict, mocap_dir: Path) -> SkeletonMotion:
    file = mocap_dir / entry["file"]
    fmt = entry["format"]
    if fmt == "bvh":
        return bvh.load(file, entry.get("units", "auto"), entry.get("up", "auto"))
    if fmt == "deepmimic":
        if "character" not in entry:
            raise ManifestError(f"{entry.get('name', file)}: a deepmimic entry needs 'character' (skeleton file)")
        return deepmimic.load(file, mocap_dir / entry["character"])
    raise ManifestError(f"{entry.get('name', file)}: format must be bvh or deepmimic, got {fmt!r}")


# ---------------------------------------------------------------------------------------------
# Build
# ---------------------------------------------------------------------------------------------


@dataclass
class BuildResult:
    single: list[tuple[MotionClip, float]] = field(default_factory=list)
    pairs: list[tuple[PairClip, float]] = field(default_factory=list)
    single_quality: list[quality.ClipQuality] = field(default_factory=list)
    pair_quality: list[quality.PairQuality] = field(default_factory=list)
    skipped: list[tuple[str, str]] = field(default_factory=list)  # (entry, why), with keep_going
    report: str = ""

    @property
    def warnings(self) -> list[str]:
        """`<clip>: <warning>` for every quality warning of every clip (pair actors included)."""
        out = [f"{q.name}: {w}" for q in self.single_quality for w in q.warnings]
        return out + [f"{a.name}: {w}" for p in self.pair_quality for a in p.actors for w in a.warnings]


# what a manifest entry that cannot be imported raises (each names the entry, file or line)
ENTRY_ERRORS = (MotionImportError, ManifestError, ClipError, OSError)
# what a build writes into the cache; anything else found there is carried over on a rebuild
BUILT = {"index.json", "single", "pair", "report.txt", "report.json", "single_contact_sheet.png",
         "pair_contact_sheet.png"}  # fmt: skip


def import_single(entry: dict, mocap_dir: Path, fps: float) -> MotionClip:
    """One manifest entry: import, cut to its time range, retarget, label."""
    motion = _load_source(entry, mocap_dir).slice(entry.get("start_s"), entry.get("end_s"))
    meta = {
        "source_file": entry["file"],
        "licence": entry.get("licence", "unknown"),
        "attribution": entry.get("attribution", ""),
        "composed": False,
    }
    clip = retarget(motion, entry["name"], meta, entry.get("skeleton"), RetargetConfig(fps=fps))
    clip.labels = labels.label_clip(clip)
    return clip


def import_pair(entry: dict, mocap_dir: Path, fps: float) -> PairClip:
    """One [[pair]] entry: both actors imported on one timeline, retargeted with one scale."""
    motions = [_load_source(entry[r], mocap_dir).slice(entry.get("start_s"), entry.get("end_s")) for r in ("red", "blue")]
    meta = {"licence": entry.get("licence", "unknown"), "attribution": entry.get("attribution", ""),
            "source_files": [entry["red"]["file"], entry["blue"]["file"]]}  # fmt: skip
    pair = retarget_pair(*motions, entry["name"], meta,
                         (entry["red"].get("skeleton"), entry["blue"].get("skeleton")),
                         RetargetConfig(fps=fps))  # fmt: skip
    for actor in pair.actors:
        actor.labels = labels.label_clip(actor)
    return pair


def build(
    manifest_path: str | Path = DEFAULT_MANIFEST,
    mocap_dir: str | Path = DEFAULT_MOCAP_DIR,
    cache_dir: str | Path | None = None,
    sheets: bool = True,
    progress=print,
    keep_going: bool = False,
) -> BuildResult:
    """Import, retarget, label and compose everything the manifest lists; write the cache.

    The cache is built in a temporary folder beside it and swapped in only when the build
    succeeds: a failure leaves the previous cache whole. An entry that cannot be imported
    raises (naming it), or with `keep_going` is left out and listed in `result.skipped`."""
    manifest = load_manifest(manifest_path)
    mocap_dir = Path(mocap_dir)
    if not mocap_dir.is_dir():
        raise FileNotFoundError(f"motion capture folder {mocap_dir} does not exist (pass --mocap-dir)")
    cache = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    result = BuildResult()
    digest = inputs_digest(manifest, mocap_dir)  # of what this build reads, taken before it reads

    def attempt(kind: str, entry: dict, load):
        try:
            return load(entry, mocap_dir, manifest.fps)
        except ENTRY_ERRORS as e:
            if not keep_going:
                raise type(e)(f"manifest {kind} entry {entry['name']!r}: {e}") from e
            result.skipped.append((entry["name"], str(e)))
            progress(f"[data] SKIPPED {entry['name']}: {e}")
            return None

    # Single-actor set.
    compose_sources = []
    for entry in manifest.single:
        if not entry.get("enabled", True):
            progress(f"[data] skip {entry['name']} (enabled = false)")
            continue
        clip = attempt("[[single]]", entry, import_single)
        if clip is None:
            continue
        clips = [clip] + ([clip.mirrored()] if entry.get("mirror", False) else [])
        for c in clips:
            result.single.append((c, float(entry.get("weight", 1.0))))
        if entry.get("compose", True) and (manifest.compose_sources is None or entry["name"] in manifest.compose_sources):
            compose_sources.append(clip)
        progress(f"[data] {entry['name']}: {clip.duration_s:.2f} s")

    # Interaction set: real pairs, then composed ones.
    for entry in manifest.pairs:
        if not entry.get("enabled", True):
            continue
        pair = attempt("[[pair]]", entry, import_pair)
        if pair is not None:
            result.pairs.append((pair, float(entry.get("weight", 1.0))))
    if manifest.compose is not None:
        for pair in compose_pairs(compose_sources, manifest.compose):
            result.pairs.append((pair, manifest.compose_weight))
        if manifest.compose.exchanges:
            for pair in exchange.compose_exchanges(compose_sources):
                result.pairs.append((pair, manifest.compose_weight))
        progress(f"[data] composed {sum(p.meta.get('composed', False) for p, _ in result.pairs)} pairs")
    if not result.single and result.skipped:
        raise MotionImportError(f"{manifest.path}: no single-actor clip could be built; the cache is unchanged")

    # Quality report (with its warnings, also on the console).
    result.single_quality = [quality.clip_quality(c) for c, _ in result.single]
    result.pair_quality = [quality.pair_quality(p) for p, _ in result.pairs]
    for warning in result.warnings:
        progress(f"[data] warning: {warning}")
    lines = [f"single-actor set: {len(result.single)} clips, {sum(c.duration_s for c, _ in result.single):.1f} s"]
    lines += ["  " + q.row() for q in result.single_quality]
    n_composed = sum(p.meta.get("composed", False) for p, _ in result.pairs)
    lines.append(f"interaction set: {len(result.pairs)} pairs ({n_composed} composed), "
                 f"{sum(p.duration_s for p, _ in result.pairs):.1f} s")  # fmt: skip
    lines += ["  " + q.row() for q in result.pair_quality]
    lines += exchange_report([p for p, _ in result.pairs])
    if result.warnings:
        lines.append(f"warnings ({len(result.warnings)}):")
        lines += [f"  {w}" for w in result.warnings]
    if result.skipped:
        lines.append(f"skipped ({len(result.skipped)} entries that could not be imported):")
        lines += [f"  {name}: {why}" for name, why in result.skipped]
    result.report = "\n".join(lines)

    cache.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{cache.name}.building-", dir=cache.parent))
    try:
        _write_cache(staging, manifest, result, sheets, digest)
        _swap_in(staging, cache)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return result


def exchange_report(pairs: list[PairClip]) -> list[str]:
    """The interaction set's exchanges (aip.motion.exchange): per exchange pair its timing and
    distance, and over the set the attacks within reach and how many were met."""
    from aip.motion.quality import facing_errors

    lines, found = [], []
    for pair in pairs:
        ex = exchange.pair_exchanges(pair)
        found += ex
        if "exchange" in pair.meta:
            first = next((e for e in ex if e.attacker == (0 if pair.meta["exchange"]["attacker"] == "red" else 1)), None)
            if first is not None:
                lines.append(f"  {pair.name:<44} attack at {first.onset / pair.fps:.2f} s, {first.distance_m:.2f} m, "
                             f"met: {first.met or 'no'}")  # fmt: skip
    stats = exchange.response_stats(found)
    dist = np.concatenate([facing_errors(p)[0] for p in pairs]) if pairs else np.zeros(1)
    return [
        f"exchanges: {stats['attacks']} attack onsets, {stats['within_reach']} within reach "
        f"({exchange.ATTACK_REACH_M} m), {stats['met']} met within {exchange.RESPONSE_WINDOW_S} s "
        f"({stats['met_by_moving']} by moving away): data_response_frac {stats['response_frac']:.2f}; "
        f"data_distance_median_m {float(np.median(dist)):.2f}",
        *lines,
    ]


def _write_cache(cache: Path, manifest: Manifest, result: BuildResult, sheets: bool, digest: str) -> None:
    """Clip files, index.json, the report and the contact sheets, into `cache`."""
    for sub in ("single", "pair"):
        (cache / sub).mkdir(parents=True, exist_ok=True)
    index = {"format": INDEX_FORMAT, "manifest": str(manifest.path), "manifest_sha256_16": manifest.digest,
             "inputs_sha256_16": digest, "fps": manifest.fps, "single": [], "pair": []}  # fmt: skip
    for clip, weight in result.single:
        clip.save(cache / "single" / f"{clip.name}.npz")
        index["single"].append({"file": f"single/{clip.name}.npz", "weight": weight, "seconds": clip.duration_s})
    for pair, weight in result.pairs:
        pair.save(cache / "pair" / f"{pair.name}.npz")
        index["pair"].append({"file": f"pair/{pair.name}.npz", "weight": weight, "seconds": pair.duration_s,
                              "composed": bool(pair.meta.get("composed", False))})  # fmt: skip
    (cache / "report.txt").write_text(result.report + "\n")
    (cache / "report.json").write_text(json.dumps(
        {"single": [quality.as_dict(q) for q in result.single_quality],
         "pair": [quality.as_dict(q) for q in result.pair_quality],
         "skipped": [{"name": n, "error": e} for n, e in result.skipped]}, indent=1))  # fmt: skip
    index["single_seconds"] = round(sum(c.duration_s for c, _ in result.single), 2)
    index["pair_seconds"] = round(sum(p.duration_s for p, _ in result.pairs), 2)
    if result.skipped:
        index["skipped"] = [n for n, _ in result.skipped]
    (cache / "index.json").write_text(json.dumps(index, indent=1))

    if sheets:
        from aip.motion import render

        render.contact_sheet([c for c, _ in result.single], cache / "single_contact_sheet.png", "single-actor set")
        if result.pairs:
            render.contact_sheet([p for p, _ in result.pairs], cache / "pair_contact_sheet.png",
                                 "interaction set (composed pairs: red left-hand side of the line)")  # fmt: skip


def _swap_in(staging: Path, cache: Path) -> None:
    """Replace `cache` by `staging` with two renames (what a build does not write is carried over)."""
    if cache.exists():
        for entry in cache.iterdir():
            if entry.name not in BUILT:
                entry.rename(staging / entry.name)
        old = cache.with_name(f".{cache.name}.old-{os.getpid()}")
        shutil.rmtree(old, ignore_errors=True)
        cache.rename(old)
        staging.rename(cache)
        shutil.rmtree(old, ignore_errors=True)
    else:
        staging.rename(cache)


# ---------------------------------------------------------------------------------------------
# Loading (the trainer's entry points)
# ---------------------------------------------------------------------------------------------


def _index(cache_dir: str | Path | None) -> tuple[Path, dict]:
    cache = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    path = cache / "index.json"
    if not path.is_file():
        raise FileNotFoundError(f"no dataset at {cache} (index.json missing): run `make data` first")
    index = json.loads(path.read_text())
    if index.get("format") != INDEX_FORMAT:
        raise ValueError(f"{path}: expected format {INDEX_FORMAT!r}, found {index.get('format')!r}")
    return cache, index


def load_single_set(cache_dir: str | Path | None = None) -> list[tuple[MotionClip, float]]:
    """The single-actor set: (clip, weight) pairs."""
    cache, index = _index(cache_dir)
    return [(MotionClip.load(cache / e["file"]), float(e["weight"])) for e in index["single"]]


def load_pair_set(cache_dir: str | Path | None = None) -> list[tuple[PairClip, float]]:
    """The interaction set: (pair, weight); actors[0] plays red, actors[1] blue."""
    cache, index = _index(cache_dir)
    return [(PairClip.load(cache / e["file"]), float(e["weight"])) for e in index["pair"]]

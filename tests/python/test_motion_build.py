"""Data builds are atomic (a failing build leaves the previous cache whole), --keep-going builds
the rest and says what it skipped, and the importer warns about clips that are likely wrong.
Small BVH files written here (the skeleton of test_motion_import), no motion capture needed."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_motion_import import bvh_text, column, rest_frames

from aip.motion import dataset, quality
from aip.motion.clip import MotionClip
from aip.motion.skeleton import MotionImportError

ENTRY = """
[[single]]
name = "{name}"
file = "{file}"
format = "bvh"
licence = "test"
"""


def guard_frames(n: int = 45) -> np.ndarray:
    """Standing, arms lowered from the T-pose: a clip that imports without warnings."""
    f = rest_frames(n)
    f[:, column("RightArm", "Zrotation")] = 70.0
    f[:, column("LeftArm", "Zrotation")] = -70.0
    return f


@pytest.fixture()
def mocap(tmp_path) -> Path:
    d = tmp_path / "mocap"
    d.mkdir()
    (d / "a.bvh").write_text(bvh_text(guard_frames()))
    (d / "b.bvh").write_text(bvh_text(guard_frames(60)))
    (d / "bad.bvh").write_text("HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n")  # cut short
    return d


def manifest(tmp_path: Path, *entries: tuple[str, str], extra: str = "") -> Path:
    path = tmp_path / f"manifest_{len(list(tmp_path.glob('manifest_*')))}.toml"
    text = "[settings]\nfps = 30.0\n[compose]\nenabled = false\n" + extra
    path.write_text(text + "".join(ENTRY.format(name=n, file=f) for n, f in entries))
    return path


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def quiet(_line: str) -> None:
    pass


def test_failed_build_leaves_the_previous_cache_whole(tmp_path, mocap):
    cache = tmp_path / "cache"
    (cache).mkdir()
    (cache / "notes.txt").write_text("not the build's")  # carried over by every rebuild
    dataset.build(manifest(tmp_path, ("a", "a.bvh"), ("b", "b.bvh")), mocap, cache, sheets=False, progress=quiet)
    before = snapshot(cache)
    assert {"index.json", "single/a.npz", "single/b.npz", "report.txt", "notes.txt"} <= set(before)

    bad = manifest(tmp_path, ("a", "a.bvh"), ("broken", "bad.bvh"), ("b", "b.bvh"))
    with pytest.raises(MotionImportError, match=r"entry 'broken': .*bad\.bvh:\d+"):
        dataset.build(bad, mocap, cache, sheets=False, progress=quiet)
    assert snapshot(cache) == before, "a failing build changed the cache"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == [], "temporary folder left behind"
    assert [c.name for c, _ in dataset.load_single_set(cache)] == ["a", "b"]

    # a successful rebuild replaces the clips (b is gone) and keeps what is not the build's
    dataset.build(manifest(tmp_path, ("a", "a.bvh")), mocap, cache, sheets=False, progress=quiet)
    assert not (cache / "single" / "b.npz").exists() and (cache / "notes.txt").read_text() == "not the build's"
    assert [e["file"] for e in json.loads((cache / "index.json").read_text())["single"]] == ["single/a.npz"]


def test_keep_going_builds_the_rest_and_reports_what_was_skipped(tmp_path, mocap):
    cache = tmp_path / "cache"
    path = manifest(tmp_path, ("a", "a.bvh"), ("broken", "bad.bvh"), ("b", "b.bvh"))
    proc = subprocess.run([sys.executable, "-m", "aip.motion", "build", "--manifest", str(path), "--mocap-dir",
                           str(mocap), "--cache-dir", str(cache), "--no-sheets", "--keep-going"],
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "[data] SKIPPED broken: " in proc.stdout and "bad.bvh" in proc.stdout
    assert proc.stderr.strip().splitlines()[-1] == "[data] skipped 1 entries that could not be imported: broken"
    index = json.loads((cache / "index.json").read_text())
    assert [e["file"] for e in index["single"]] == ["single/a.npz", "single/b.npz"]
    assert index["skipped"] == ["broken"]
    assert "skipped (1 entries" in (cache / "report.txt").read_text()
    assert all((cache / e["file"]).is_file() for e in index["single"])

    # without --keep-going: exit 1, one error line naming the entry, nothing written
    proc = subprocess.run([sys.executable, "-m", "aip.motion", "build", "--manifest", str(path), "--mocap-dir",
                           str(mocap), "--cache-dir", str(tmp_path / "fresh"), "--no-sheets"],
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 1 and "entry 'broken'" in proc.stderr.splitlines()[0]
    assert not (tmp_path / "fresh").exists()


def standing_clip(seconds: float = 4.0) -> MotionClip:
    """The boxer with every hinge at 0, soles on the floor."""
    n = round(30 * seconds)
    qpos = np.zeros((n, 35))
    qpos[:, 3] = 1.0
    probe = MotionClip("probe", 30.0, qpos[:1].copy())
    qpos[:, 2] = -quality.lowest_geom_points(probe)[0]
    return MotionClip("standing", 30.0, qpos, {"retarget": {"scale": 1.0}})


def test_quality_warns_about_clips_that_are_likely_wrong():
    clean = quality.clip_quality(standing_clip())
    assert clean.warnings == [] and clean.contact_fraction == 1.0 and clean.pelvis_tilt_median_deg < 1e-6

    clip = standing_clip()
    clip.meta["retarget"]["scale"] = 1.6
    assert quality.clip_quality(clip).warnings == [
        "retarget scale 1.600 outside 0.8-1.25 (source units or skeleton misread?)"]

    clip = standing_clip()
    clip.qpos[30:66, 2] += 0.2  # 1.2 s in the air
    q = quality.clip_quality(clip)
    assert q.airborne_max_s == pytest.approx(1.2) and q.contact_fraction == pytest.approx(0.7)
    assert q.warnings == ["both feet off the floor for 1.20 s (more than 1 s)"]

    clip = standing_clip()
    clip.qpos[:70, 2] += 0.2  # 2.3 s off the floor of 4 s: contact fraction 0.42
    assert [w.split(" (")[0] for w in quality.clip_quality(clip).warnings] == [
        "contact fraction 0.42 under 0.5", "both feet off the floor for 2.33 s"]

    clip = standing_clip()
    tilt = np.deg2rad(20.0)  # pitched 20 degrees forward about the pelvis' y axis
    clip.qpos[:, 3:7] = [np.cos(tilt / 2), 0.0, np.sin(tilt / 2), 0.0]
    q = quality.clip_quality(clip)
    assert q.pelvis_tilt_median_deg == pytest.approx(20.0, abs=1e-6)
    assert "median pelvis tilt 20.0 deg over 10 deg (up axis or pelvis mapping off?)" in q.warnings


def test_build_prints_the_warnings_and_keeps_them_in_the_report(tmp_path, mocap):
    lines: list[str] = []
    path = manifest(tmp_path, ("a", "a.bvh"))
    path.write_text(path.read_text() + 'units = "inch"\n')  # centimetres read as inches
    result = dataset.build(path, mocap, tmp_path / "cache", sheets=False, progress=lines.append)
    expected = "a: retarget scale 0.394 outside 0.8-1.25 (source units or skeleton misread?)"
    assert result.warnings == [expected]
    assert f"[data] warning: {expected}" in lines
    assert f"  {expected}" in (tmp_path / "cache" / "report.txt").read_text().splitlines()
    report = json.loads((tmp_path / "cache" / "report.json").read_text())
    assert report["single"][0]["warnings"] == [expected.removeprefix("a: ")]


def test_if_stale_rebuilds_only_when_an_input_changed(tmp_path, mocap):
    cache = tmp_path / "cache"
    path = manifest(tmp_path, ("a", "a.bvh"))

    def build_if_stale():
        proc = subprocess.run([sys.executable, "-m", "aip.motion", "build", "--manifest", str(path), "--mocap-dir",
                               str(mocap), "--cache-dir", str(cache), "--no-sheets", "--if-stale"],
                              capture_output=True, text=True, timeout=300)  # fmt: skip
        assert proc.returncode == 0, proc.stdout + proc.stderr
        return proc.stdout

    assert "[data] wrote" in build_if_stale()  # no cache yet
    assert dataset.is_current(path, mocap, cache)
    assert build_if_stale().strip() == f"[data] {cache} is up to date"
    frames = MotionClip.load(cache / "single" / "a.npz").num_frames

    # a changed clip file makes the cache stale: rebuilt, with the new clip's frames
    (mocap / "a.bvh").write_text(bvh_text(guard_frames(90)))
    assert not dataset.is_current(path, mocap, cache)
    assert "[data] wrote" in build_if_stale()
    assert MotionClip.load(cache / "single" / "a.npz").num_frames > frames
    assert dataset.is_current(path, mocap, cache)

    # so does a changed manifest, and an index written before inputs were hashed
    path.write_text(path.read_text().replace('licence = "test"', 'licence = "test"\nweight = 2.0'))
    assert not dataset.is_current(path, mocap, cache)
    build_if_stale()
    index = json.loads((cache / "index.json").read_text())
    del index["inputs_sha256_16"]
    (cache / "index.json").write_text(json.dumps(index))
    assert not dataset.is_current(path, mocap, cache)

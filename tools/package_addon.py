#!/usr/bin/env python3
"""The Godot addon as a versioned zip in the Asset Library's layout (`make addon`):

    dist/aip-addon-<version>.zip
      aip-addon-<version>/addons/aip/
        aip.gdextension (+ .uid), README.md, icons/ (+ .import), models/arena.xml
        bin/libaip.linux.template_{debug,release}.x86_64.so, libmujoco.so.4.0.1, libonnxruntime.so.1
        licenses/   ours (the repository's LICENSE, where it has one), MuJoCo (Apache-2.0) and
                    ONNX Runtime (MIT) with their third-party notices, from the installed wheels

The Asset Library installs what lies under the zip's single top folder. The version is the
project's (pyproject.toml). Entries are sorted and dated from SOURCE_DATE_EPOCH (default: the
last commit), so that the same inputs give the same zip.

    python tools/package_addon.py [-o DIR]
"""

from __future__ import annotations

import argparse
import importlib.metadata
import os
import subprocess
import sys
import time
import tomllib
import zipfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ADDON = REPO / "demo_project" / "addons" / "aip"
LIBRARIES = ["libaip.linux.template_debug.x86_64.so", "libaip.linux.template_release.x86_64.so",
             "libmujoco.so.4.0.1", "libonnxruntime.so.1"]  # fmt: skip
ADDON_FILES = ["aip.gdextension", "aip.gdextension.uid", "README.md", "models/arena.xml"]


class PackageError(Exception):
    pass


def version() -> str:
    return tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["version"]


def _dist_file(dist: str, suffix: str) -> Path:
    """A file of an installed distribution whose path ends with suffix."""
    try:
        d = importlib.metadata.distribution(dist)
    except importlib.metadata.PackageNotFoundError as e:
        raise PackageError(f"the {dist} wheel is not installed (run tools/setup.sh): its licence is needed") from e
    for f in d.files or []:
        if str(f).endswith(suffix):
            return Path(d.locate_file(f))
    raise PackageError(f"no {suffix} in the installed {dist} wheel")


def licenses() -> dict[str, Path]:
    """Name in licenses/ -> source file."""
    out = {
        "MuJoCo-LICENSE.txt": _dist_file("mujoco-core", "licenses/LICENSE"),
        "MuJoCo-THIRD_PARTY.md": _dist_file("mujoco-core", "licenses/LICENSES_THIRD_PARTY.md"),
        "onnxruntime-LICENSE.txt": _dist_file("onnxruntime", "onnxruntime/LICENSE"),
        "onnxruntime-ThirdPartyNotices.txt": _dist_file("onnxruntime", "onnxruntime/ThirdPartyNotices.txt"),
    }
    ours = REPO / "LICENSE"
    if ours.exists():
        out["LICENSE.txt"] = ours
    return out


def entries() -> dict[str, Path]:
    """Path inside addons/aip/ -> source file."""
    out: dict[str, Path] = {}
    for name in ADDON_FILES:
        out[name] = ADDON / name
    for icon in sorted((ADDON / "icons").glob("*.svg")):
        out[f"icons/{icon.name}"] = icon
        imported = icon.with_name(icon.name + ".import")  # the icon's uid and import settings
        if imported.exists():
            out[f"icons/{imported.name}"] = imported
    for lib in LIBRARIES:
        out[f"bin/{lib}"] = ADDON / "bin" / lib
    for name, src in licenses().items():
        out[f"licenses/{name}"] = src
    missing = [str(src) for src in out.values() if not src.is_file()]
    if missing:
        raise PackageError("missing (run `make build`): " + ", ".join(missing))
    return out


def _stamp() -> tuple[int, int, int, int, int, int]:
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch is None:
        git = subprocess.run(["git", "log", "-1", "--format=%ct"], cwd=REPO, capture_output=True, text=True)
        epoch = git.stdout.strip() or "315532800"
    return time.gmtime(max(int(epoch), 315532800))[:6]  # zip dates start in 1980


def build(out_dir: Path) -> Path:
    v = version()
    root = f"aip-addon-{v}"
    files = entries()
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / f"{root}.zip"
    tmp = path.with_suffix(".zip.tmp")
    stamp = _stamp()
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED) as z:
        for name in sorted(files):
            src = files[name]
            info = zipfile.ZipInfo(f"{root}/addons/aip/{name}", date_time=stamp)
            info.compress_type = zipfile.ZIP_DEFLATED
            mode = 0o755 if name.startswith("bin/") else 0o644
            info.external_attr = (0o100000 | mode) << 16
            z.writestr(info, src.read_bytes())
    tmp.replace(path)
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-o", "--out", type=Path, default=REPO / "dist", help="output folder (default: dist/)")
    args = parser.parse_args(argv)
    try:
        path = build(args.out)
    except PackageError as e:
        print(f"package_addon: {e}", file=sys.stderr)
        return 1
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
    if not (REPO / "LICENSE").exists():
        print("package_addon: warning: the repository has no LICENSE: the zip carries only the "
              "third-party licences", file=sys.stderr)  # fmt: skip
    print(f"{path} ({path.stat().st_size / 1e6:.1f} MB, {len(names)} files)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

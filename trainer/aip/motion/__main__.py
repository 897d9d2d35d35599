"""`python -m aip.motion build [--manifest M] [--mocap-dir D] [--cache-dir C] [--no-sheets]
[--if-stale] [--keep-going]`: build the single-actor and interaction sets into the cache and print
the quality report; with --if-stale only when the cache was built from other inputs (the
manifest, the clip files, the importer's code). The cache is replaced only when the build
succeeds; with --keep-going an entry that cannot be imported is left out, the rest is built, and
the skipped entries are listed (exit status 1 then, as `make -k`).

`python -m aip.motion sheet CLIP.npz... --out sheet.png`: a contact sheet of clip files.

`python -m aip.motion puppet -o FILE`: the player's puppet clips for the Godot runtime."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from aip.motion import dataset


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m aip.motion", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="build the datasets into the cache")
    b.add_argument("--manifest", type=Path, default=dataset.DEFAULT_MANIFEST)
    b.add_argument("--mocap-dir", type=Path, default=dataset.DEFAULT_MOCAP_DIR)
    b.add_argument("--cache-dir", type=Path, default=None, help="default $AIP_DATA_DIR or ~/.cache/aip/data")
    b.add_argument("--no-sheets", action="store_true", help="skip the contact sheet PNGs")
    b.add_argument("--if-stale", action="store_true",
                   help="build only when the cache is missing or was built from other inputs (manifest, clips, importer)")
    b.add_argument("--keep-going", action="store_true",
                   help="leave out entries that cannot be imported, build the rest, list what was skipped")
    s = sub.add_parser("sheet", help="contact sheet of clip files")
    s.add_argument("clips", nargs="+", type=Path)
    s.add_argument("--out", type=Path, required=True)
    p = sub.add_parser("puppet", help="write the puppet clip library for the Godot runtime")
    p.add_argument("-o", "--out", type=Path, required=True)
    p.add_argument("--cache-dir", type=Path, default=None)
    p.add_argument("--played", action="store_true",
                   help="pick per command the closest segment the clip player plays as that command (docs/decisions.md)")
    args = parser.parse_args(argv)

    if args.command == "puppet":
        from aip.motion import puppet

        try:
            summary = puppet.build(args.out, args.cache_dir, args.played)
        except (ValueError, FileNotFoundError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 1
        print(f"[puppet] wrote {args.out}: {summary}")
        return 0

    if args.command == "build":
        start = time.time()
        cache = args.cache_dir or dataset.default_cache_dir()
        try:
            if args.if_stale and dataset.is_current(args.manifest, args.mocap_dir, args.cache_dir):
                print(f"[data] {cache} is up to date")
                return 0
        except (ValueError, OSError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 1
        try:
            result = dataset.build(args.manifest, args.mocap_dir, args.cache_dir, sheets=not args.no_sheets,
                                   keep_going=args.keep_going)
        except (ValueError, OSError) as e:
            print(f"error: {e}", file=sys.stderr)
            print("[data] nothing written: the cache is as it was", file=sys.stderr)
            return 1
        print(result.report)
        print(f"[data] wrote {cache} in {time.time() - start:.1f} s")
        if result.skipped:
            names = ", ".join(name for name, _ in result.skipped)
            print(f"[data] skipped {len(result.skipped)} entries that could not be imported: {names}", file=sys.stderr)
            return 1
        return 0

    from aip.motion import render
    from aip.motion.clip import ClipError, MotionClip, PairClip

    items = []
    for path in args.clips:
        try:
            items.append(MotionClip.load(path))
        except ClipError:
            items.append(PairClip.load(path))
    print(render.contact_sheet(items, args.out, ", ".join(p.name for p in args.clips)))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Contact sheet of a Movie Maker recording: N frames, evenly spaced, in a grid PNG.

    python tools/avi_sheet.py out/demo.avi out/demo_sheet.png [--frames 12] [--cols 4]

Godot's Movie Maker writes Motion-JPEG AVI files: every frame is a complete JPEG in its own
chunk, so no video decoder is needed."""

from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path

from PIL import Image, ImageDraw


def jpeg_frames(data: bytes) -> list[bytes]:
    """The JPEG images stored in an MJPEG AVI, in order: the payloads of its '00db' video chunks
    (Movie Maker's tag; '00dc' in other writers), each a four-byte tag, a little-endian size and
    the data."""
    out, pos = [], 0
    tag = b"00db" if data.find(b"00db") >= 0 else b"00dc"
    while (pos := data.find(tag, pos)) >= 0:
        size = int.from_bytes(data[pos + 4 : pos + 8], "little")
        payload = data[pos + 8 : pos + 8 + size]
        if payload[:2] == b"\xff\xd8" and len(payload) == size:
            out.append(payload)
            pos += 8 + size
        else:
            pos += 4
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("video", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--frames", type=int, default=12)
    ap.add_argument("--cols", type=int, default=4)
    ap.add_argument("--width", type=int, default=480, help="width of each frame in the sheet")
    ap.add_argument("--fps", type=float, default=30.0, help="to label frames with their time")
    args = ap.parse_args(argv)
    frames = jpeg_frames(args.video.read_bytes())
    if not frames:
        print(f"{args.video}: no JPEG frames found (not a Movie Maker MJPEG AVI?)", file=sys.stderr)
        return 1
    n = min(args.frames, len(frames))
    picks = [round(i * (len(frames) - 1) / max(n - 1, 1)) for i in range(n)]
    tiles = []
    for i in picks:
        im = Image.open(io.BytesIO(frames[i])).convert("RGB")
        im = im.resize((args.width, round(im.height * args.width / im.width)))
        ImageDraw.Draw(im).text((6, 4), f"{i / args.fps:.1f} s", fill=(255, 255, 0))
        tiles.append(im)
    cols = min(args.cols, n)
    rows = (n + cols - 1) // cols
    w, h = tiles[0].size
    sheet = Image.new("RGB", (cols * w, rows * h))
    for k, im in enumerate(tiles):
        sheet.paste(im, ((k % cols) * w, (k // cols) * h))
    sheet.save(args.out)
    print(f"contact sheet: {args.out} ({n} of {len(frames)} frames)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""tools/avi_sheet.py: frames found in a Movie Maker-style MJPEG AVI, and the sheet it draws."""

from __future__ import annotations

import io
import sys
from pathlib import Path

from PIL import Image

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools"))
import avi_sheet  # noqa: E402


def jpeg(colour: tuple[int, int, int]) -> bytes:
    buf = io.BytesIO()
    Image.new("RGB", (64, 36), colour).save(buf, "JPEG")
    return buf.getvalue()


def fake_avi(frames: list[bytes]) -> bytes:
    """RIFF header, then per frame a '00db' chunk (tag, little-endian size, JPEG) and an audio
    chunk in between, as Movie Maker interleaves them."""
    out = b"RIFF\x00\x00\x00\x00AVI LIST\x10\x00\x00\x00hdrl" + b"\x00" * 12 + b"LIST____movi"
    for f in frames:
        out += b"00db" + len(f).to_bytes(4, "little") + f
        out += b"01wb" + (8).to_bytes(4, "little") + b"\x00" * 8
    return out


def test_frames_come_out_whole_and_in_order(tmp_path):
    colours = [(255, 0, 0), (0, 255, 0), (0, 0, 255)]
    frames = avi_sheet.jpeg_frames(fake_avi([jpeg(c) for c in colours]))
    assert len(frames) == 3
    got = [Image.open(io.BytesIO(f)).convert("RGB").getpixel((32, 18)) for f in frames]
    for g, c in zip(got, colours):
        assert max(abs(a - b) for a, b in zip(g, c)) < 12

    video, sheet = tmp_path / "v.avi", tmp_path / "s.png"
    video.write_bytes(fake_avi([jpeg(c) for c in colours]))
    assert avi_sheet.main([str(video), str(sheet), "--frames", "3", "--cols", "3", "--width", "64"]) == 0
    im = Image.open(sheet)
    assert im.size == (192, 36)
    assert im.convert("RGB").getpixel((64 + 40, 30))[1] > 200  # the middle tile is the green frame


def test_a_file_without_frames_is_refused(tmp_path, capsys):
    bad = tmp_path / "x.avi"
    bad.write_bytes(b"RIFF not a video")
    assert avi_sheet.main([str(bad), str(tmp_path / "s.png")]) == 1
    assert "no JPEG frames" in capsys.readouterr().err

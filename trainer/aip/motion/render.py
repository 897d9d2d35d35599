"""Pictures of clips: MuJoCo's offscreen renderer (EGL or OSMesa software GL), matplotlib stick
figures where no GL context can be made.

`contact_sheet(items, path)` writes one PNG: a row per clip or pair, `columns` frames across,
each titled with the time and the frame's label. `render_frames(clip, times)` gives the images.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

os.environ.setdefault("MUJOCO_GL", "egl")

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import mujoco

from aip import character, names
from aip.motion import rotations as rot
from aip.motion.clip import MotionClip, PairClip

TILE_W, TILE_H = 320, 240


class _Scene:
    """A model, its data and (when GL works) a renderer."""

    def __init__(self, xml: str):
        self.model = mujoco.MjModel.from_xml_string(xml)
        self.data = mujoco.MjData(self.model)
        try:
            self.renderer = mujoco.Renderer(self.model, TILE_H, TILE_W)
        except Exception as e:  # noqa: BLE001 - any GL failure means: fall back to matplotlib
            print(f"[render] no GL context ({type(e).__name__}: {e}); drawing stick figures")
            self.renderer = None

    def image(self, qpos: np.ndarray, lookat: np.ndarray, azimuth_deg: float, distance: float) -> np.ndarray:
        self.data.qpos[:] = qpos
        mujoco.mj_forward(self.model, self.data)
        if self.renderer is None:
            return _stick_image(self.model, self.data, lookat, azimuth_deg)
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = lookat
        cam.azimuth, cam.elevation, cam.distance = azimuth_deg, -10.0, distance
        self.renderer.update_scene(self.data, camera=cam)
        return self.renderer.render().copy()


def _stick_image(model, data, lookat, azimuth_deg) -> np.ndarray:
    """Side view of the body tree as lines (fallback without GL)."""
    az = np.deg2rad(azimuth_deg)
    right = np.array([np.sin(az), -np.cos(az), 0.0])  # screen x for MuJoCo's azimuth convention
    fig = plt.figure(figsize=(TILE_W / 100, TILE_H / 100), dpi=100)
    ax = fig.add_axes([0, 0, 1, 1])
    for b in range(2, model.nbody):
        p = model.body_parentid[b]
        if p == 0:
            continue
        a, c = data.xpos[p] - lookat, data.xpos[b] - lookat
        ax.plot([a @ right, c @ right], [a[2] + lookat[2], c[2] + lookat[2]], "k-", lw=2)
    ax.set_xlim(-1.5, 1.5)
    ax.set_ylim(0, 2.2)
    ax.axis("off")
    fig.canvas.draw()
    img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)
    return img


def render_frames(item: MotionClip | PairClip, times_s: np.ndarray, scene: _Scene | None = None) -> list[np.ndarray]:
    """Images of a clip (side view of the boxer) or pair (side view of the pair)."""
    if isinstance(item, PairClip):
        scene = scene or _Scene(character.arena_xml())
        red, blue = item.actors
        q = np.concatenate([red.sample(times_s), blue.sample(times_s)], axis=1)
        out = []
        for qt in q:
            mid = 0.5 * (qt[0:3] + qt[35:38])
            d = qt[35:37] - qt[0:2]
            # Look across the line between the fighters.
            az = np.rad2deg(np.arctan2(d[1], d[0])) + 90.0
            out.append(scene.image(qt, np.array([mid[0], mid[1], 0.95]), az, 4.2))
        return out
    scene = scene or _Scene(character.boxer_xml())
    q = item.sample(times_s)
    out = []
    for qt in q:
        yaw = float(rot.heading_yaw(qt[3:7]))
        # Camera on the boxer's right, so its forward is to the right in the picture.
        out.append(scene.image(qt, np.array([qt[0], qt[1], 0.95]), np.rad2deg(yaw) + 90.0, 3.0))
    return out


def _label_at(clip: MotionClip, t: float) -> str:
    if clip.labels is None:
        return ""
    return str(clip.labels[min(round(float(t) * clip.fps), clip.num_frames - 1)])


def pick_times(item: MotionClip | PairClip, columns: int) -> np.ndarray:
    """Evenly spread times, each moved to the nearest punch within half a spacing if any, so
    the sheet shows punches."""
    clip = item.actors[0] if isinstance(item, PairClip) else item
    times = np.linspace(0, clip.duration_s, columns + 2)[1:-1]
    if clip.labels is None:
        return times
    punch_t = clip.frame_times()[np.char.startswith(clip.labels.astype(str), "punch")]
    half = 0.5 * clip.duration_s / (columns + 1)
    out = []
    for t in times:
        near = punch_t[np.abs(punch_t - t) < half]
        out.append(float(near[np.argmin(np.abs(near - t))]) if near.size else float(t))
    return np.array(out)


def contact_sheet(items: list[MotionClip | PairClip], path: str | Path, title: str, columns: int = 6) -> Path:
    """One PNG: a row per item, `columns` frames across, titled with time and labels."""
    if not items:
        raise ValueError("contact sheet of no clips")
    path = Path(path)
    boxer_scene = arena_scene = None
    fig, axes = plt.subplots(len(items), columns, figsize=(columns * 2.4, len(items) * 1.95), squeeze=False)
    for row, item in enumerate(items):
        times = pick_times(item, columns)
        if isinstance(item, PairClip):
            arena_scene = arena_scene or _Scene(character.arena_xml())
            images = render_frames(item, times, arena_scene)
        else:
            boxer_scene = boxer_scene or _Scene(character.boxer_xml())
            images = render_frames(item, times, boxer_scene)
        for col, (img, t) in enumerate(zip(images, times, strict=True)):
            ax = axes[row, col]
            ax.imshow(img)
            ax.set_xticks([])
            ax.set_yticks([])
            if isinstance(item, PairClip):
                red, blue = item.actors
                text = f"{t:.1f}s R:{_label_at(red, t)} B:{_label_at(blue, t)}"
            else:
                text = f"{t:.1f}s {_label_at(item, t)}"
            ax.set_title(text, fontsize=6)
            if col == 0:
                ax.set_ylabel(item.name, fontsize=6)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


__all__ = ["contact_sheet", "names", "pick_times", "render_frames"]

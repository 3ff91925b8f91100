"""The lay-up video: camera presets, cloth drawn into each frame, a caption, H.264 via imageio-ffmpeg.

Owns the video of a simulation: `Recorder` captures a frame every ``time_lapse / FPS`` process
seconds (the process clock in `pipeline.physics.simulator` asks it `due` and hands it the scene,
the plies' meshes and what the robots are doing) and writes them through `VideoWriter`.

A frame is the rigid world from `pipeline.physics.scene.Scene.render` (PyBullet's TinyRenderer,
with its eye-space depth), over a precomputed floor-and-sky `backdrop`, with every ply's current
particle mesh rasterised on top by `draw_cloth` (z-tested against the rendered depth, flat
Lambert shading). TinyRenderer ignores debug text, so the caption is drawn with Pillow.
imageio-ffmpeg's wheel carries its own ffmpeg, so H.264 works offline.

Measured here (2 cores): TinyRenderer 854×480 of the two-robot cell without a floor body about
0.06 s a frame (with a floor box 0.15 s: it pays per covered pixel, hence the painted floor);
pushing cloth into PyBullet soft bodies instead cost 0.2–0.5 s per cloth per frame on the mold.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import imageio_ffmpeg
import numba
import numpy as np
from pipeline.physics.bullet import pybullet
from PIL import Image, ImageDraw, ImageFont

from pipeline.cell.model import Cell
from pipeline.physics.scene import Scene

WIDTH, HEIGHT = 854, 480
FPS = 15
DEFAULT_VIDEO_SECONDS = 60.0
"""With no time-lapse given, the factor is chosen so the whole process lasts about this long on screen."""

CAMERAS = ("overview", "table", "mold")

PLY_PALETTE = [
    (0.85, 0.15, 0.15), (0.10, 0.45, 0.85), (0.95, 0.65, 0.05), (0.15, 0.65, 0.25),
    (0.60, 0.20, 0.70), (0.05, 0.70, 0.75), (0.90, 0.35, 0.60), (0.45, 0.30, 0.10),
]
"""Saturated colours, all readable against the grey-blue mold and the brown table."""


def ply_rgba(index: int) -> tuple[float, float, float, float]:
    """The drawing colour of the ply with stacking index ``index``."""
    return (*PLY_PALETTE[index % len(PLY_PALETTE)], 1.0)


def default_time_lapse(process_seconds: float) -> float:
    """Process seconds per video second so the process fits in about `DEFAULT_VIDEO_SECONDS` (≥ 1)."""
    return max(1.0, process_seconds / DEFAULT_VIDEO_SECONDS)


NEAR_M, FAR_M = 0.1, 60.0
LIGHT_W = np.array([0.35, -0.45, 0.82]) / np.linalg.norm([0.35, -0.45, 0.82])


@dataclass(frozen=True)
class Camera:
    """PyBullet's column-major 16-lists, and the clip planes of the projection."""

    view: list[float]
    projection: list[float]
    near_m: float = NEAR_M
    far_m: float = FAR_M

    def matrix(self) -> np.ndarray:
        """(4, 4) projection · view (row-major, acting on column vectors)."""
        view = np.asarray(self.view, float).reshape(4, 4).T
        projection = np.asarray(self.projection, float).reshape(4, 4).T
        return projection @ view


def camera(cell: Cell, preset: str, mold_center_m: Optional[np.ndarray] = None) -> Camera:
    """PyBullet view/projection matrices of a preset: ``overview`` (the whole cell from a corner
    above), ``table`` (the pick table from above the robots' side), ``mold`` (the form)."""
    if preset not in CAMERAS:
        raise ValueError(f"camera {preset!r} is not one of {', '.join(CAMERAS)}")
    table = np.array([cell.spec.table.center[0], cell.spec.table.center[1], cell.spec.table.top_z]) / 1000
    mold = np.asarray(mold_center_m if mold_center_m is not None else np.array(cell.spec.mold.center) / 1000, float)
    if preset == "overview":
        target = 0.5 * (table + mold)
        span = np.linalg.norm(mold - table) + 4.0
        eye = target + np.array([-0.35, -0.7, 0.9]) / np.linalg.norm([-0.35, -0.7, 0.9]) * span * 1.1
        fov = 50
    elif preset == "table":
        target = table
        eye = table + np.array([-2.0, -3.5, 4.5])
        fov = 55
    else:
        target = mold
        eye = mold + np.array([2.0, -3.5, 4.5])
        fov = 55
    view = pybullet.computeViewMatrix(eye.tolist(), target.tolist(), [0, 0, 1])
    projection = pybullet.computeProjectionMatrixFOV(fov, WIDTH / HEIGHT, NEAR_M, FAR_M)
    return Camera(list(view), list(projection))


def backdrop(cam: Camera, width: int = WIDTH, height: int = HEIGHT) -> np.ndarray:
    """The floor (z = 0, 1 m tiles) and the sky as seen by ``cam``: (height, width, 3) uint8.

    Each pixel's view ray comes from inverting PyBullet's (column-major) projection·view matrix.
    """
    inverse = np.linalg.inv(cam.matrix())
    xs = (np.arange(width) + 0.5) / width * 2 - 1
    ys = 1 - (np.arange(height) + 0.5) / height * 2
    X, Y = np.meshgrid(xs, ys)
    near = np.stack([X, Y, -np.ones_like(X), np.ones_like(X)], axis=-1) @ inverse.T
    far = np.stack([X, Y, np.ones_like(X), np.ones_like(X)], axis=-1) @ inverse.T
    near = near[..., :3] / near[..., 3:]
    far = far[..., :3] / far[..., 3:]
    direction = far - near
    down = direction[..., 2] < -1e-9
    s = np.where(down, -near[..., 2] / np.where(down, direction[..., 2], -1.0), 0.0)
    hit = near + s[..., None] * direction
    tile = (np.floor(hit[..., 0]).astype(int) + np.floor(hit[..., 1]).astype(int)) % 2
    floor = np.where(tile[..., None] == 0, np.array([208, 208, 202]), np.array([196, 196, 190]))
    sky = np.array([236, 240, 245])
    image = np.where(down[..., None], floor, sky)
    return image.astype(np.uint8)


def compose(rgb: np.ndarray, depth_m: np.ndarray, backdrop_rgb: np.ndarray) -> np.ndarray:
    """The rendered scene over the backdrop where nothing was drawn (depth ``inf``)."""
    return np.where(np.isinf(depth_m)[..., None], backdrop_rgb, rgb)


@numba.njit(cache=True)
def _raster(image, depth, cloth_depth, px, py, pw, tris, shade, rgb, bias_rigid, bias_cloth):
    height, width = depth.shape
    for t in range(tris.shape[0]):
        a, b, c = tris[t, 0], tris[t, 1], tris[t, 2]
        if pw[a] <= 0 or pw[b] <= 0 or pw[c] <= 0:
            continue
        x0, y0, x1, y1, x2, y2 = px[a], py[a], px[b], py[b], px[c], py[c]
        area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)
        if abs(area) < 1e-12:
            continue
        i0 = max(int(np.floor(min(x0, x1, x2))), 0)
        i1 = min(int(np.ceil(max(x0, x1, x2))), width - 1)
        j0 = max(int(np.floor(min(y0, y1, y2))), 0)
        j1 = min(int(np.ceil(max(y0, y1, y2))), height - 1)
        k = shade[t]
        for j in range(j0, j1 + 1):
            yc = j + 0.5
            for i in range(i0, i1 + 1):
                xc = i + 0.5
                w0 = ((x1 - xc) * (y2 - yc) - (x2 - xc) * (y1 - yc)) / area
                w1 = ((x2 - xc) * (y0 - yc) - (x0 - xc) * (y2 - yc)) / area
                w2 = 1.0 - w0 - w1
                if w0 < 0 or w1 < 0 or w2 < 0:
                    continue
                z = w0 * pw[a] + w1 * pw[b] + w2 * pw[c]
                if z > depth[j, i] + bias_rigid or z > cloth_depth[j, i] + bias_cloth:
                    continue
                cloth_depth[j, i] = min(z, cloth_depth[j, i])
                for ch in range(3):
                    image[j, i, ch] = min(255.0, rgb[ch] * k)


def draw_cloth(image: np.ndarray, depth_m: np.ndarray, cloth_depth_m: np.ndarray, cam: Camera,
               x: np.ndarray, triangles: np.ndarray, rgba) -> None:
    """Rasterise a cloth mesh (``x`` (p, 3) m, ``triangles`` (t, 3)) into ``image`` in place.

    Hidden where the rigid world's eye depth ``depth_m`` is nearer (by more than 10 mm: a ply lies
    0.15 mm on a mold drawn from chords); a cloth drawn later wins over ``cloth_depth_m`` (updated)
    within 3 mm, so a stack shows its top ply when drawn in stacking order. Two-sided Lambert shading.
    """
    height, width = depth_m.shape
    clip = np.column_stack([x, np.ones(len(x))]) @ cam.matrix().T
    w = clip[:, 3]
    safe = np.where(np.abs(w) < 1e-9, 1e-9, w)
    px = (clip[:, 0] / safe + 1) * 0.5 * width
    py = (1 - clip[:, 1] / safe) * 0.5 * height
    corners = x[triangles]
    normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
    shade = 0.45 + 0.55 * np.abs(normal @ LIGHT_W)
    rgb = np.asarray(rgba[:3], float) * 255.0
    _raster(image, depth_m, cloth_depth_m, px, py, w, np.ascontiguousarray(triangles, dtype=np.int64),
            shade, rgb, 0.010, 0.003)


def caption(frame: np.ndarray, lines: list[str]) -> np.ndarray:
    """``frame`` (h, w, 3) uint8 with ``lines`` of text drawn top-left on a translucent band."""
    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image, "RGBA")
    font = ImageFont.load_default(size=16)
    height = 8 + 20 * len(lines)
    draw.rectangle([0, 0, frame.shape[1], height], fill=(255, 255, 255, 170))
    for i, line in enumerate(lines):
        draw.text((10, 5 + 20 * i), line, fill=(20, 20, 20, 255), font=font)
    return np.asarray(image)


class VideoWriter:
    """H.264 (yuv420p) MP4 writer; ``add(frame (h, w, 3) uint8)``, then ``close()``."""

    def __init__(self, path: Path, fps: int = FPS, size: tuple[int, int] = (WIDTH, HEIGHT)):
        self.size = size
        self.frames = 0
        self._writer = imageio_ffmpeg.write_frames(
            str(path), size, fps=fps, codec="libx264", pix_fmt_out="yuv420p", macro_block_size=2, quality=6
        )
        self._writer.send(None)

    def add(self, frame: np.ndarray) -> None:
        if frame.shape != (self.size[1], self.size[0], 3):
            raise ValueError(f"frame of shape {frame.shape}, expected {(self.size[1], self.size[0], 3)}")
        self._writer.send(np.ascontiguousarray(frame, dtype=np.uint8))
        self.frames += 1

    def close(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None


def decode_info(path: Path) -> tuple[int, tuple[int, int], str]:
    """(frame count, (width, height), codec) of a video, decoding it with imageio-ffmpeg."""
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = reader.__next__()
    count = sum(1 for _ in reader)
    return count, tuple(meta["size"]), meta.get("codec", "")


class Recorder:
    """The video of a run: a frame every ``time_lapse / FPS`` process seconds, through ``preset``'s
    camera (`camera`, aimed at ``target_m`` (3,), the mold's centre), written to ``path``.

    ``time_lapse`` (process seconds per video second) defaults to `default_time_lapse` of
    ``process_end_s``. Ask `due(t_s)` every tick and `capture` when it is; `close` at the end.
    """

    def __init__(self, path: Path, cell: Cell, preset: str, target_m: np.ndarray, process_end_s: float,
                 time_lapse: Optional[float] = None):
        self.time_lapse = float(time_lapse) if time_lapse else default_time_lapse(process_end_s)
        self.frame_dt_s = self.time_lapse / FPS
        self.total_frames = int(process_end_s / self.frame_dt_s) + 1
        self.camera = camera(cell, preset, target_m)
        self._backdrop = backdrop(self.camera)
        self._writer = VideoWriter(path)
        self._next_s = 0.0

    @property
    def frames(self) -> int:
        return self._writer.frames

    def due(self, t_s: float) -> bool:
        """A frame is due at process time ``t_s``."""
        return t_s >= self._next_s - 1e-9

    def capture(self, scene: Scene, t_s: float, plies: list[tuple[int, np.ndarray, np.ndarray]],
                doing: list[str]) -> None:
        """One frame: the ``scene`` as posed now, every ply of ``plies`` ((stacking index, x (p, 3) m,
        triangles (t, 3)) in drawing order) rasterised over it, the time and ``doing`` as caption."""
        cam = self.camera
        image, depth = scene.render(cam.view, cam.projection, WIDTH, HEIGHT, cam.near_m, cam.far_m)
        image = compose(image, depth, self._backdrop)
        cloth_depth = np.full(depth.shape, np.inf)
        for index, x, triangles in plies:
            draw_cloth(image, depth, cloth_depth, cam, x, triangles, ply_rgba(index))
        lines = [f"t = {t_s:7.1f} s   (time-lapse x{self.time_lapse:.0f})", "   ".join(doing) or "idle"]
        self._writer.add(caption(image, lines))
        self._next_s += self.frame_dt_s

    def close(self) -> None:
        self._writer.close()


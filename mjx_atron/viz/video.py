"""Videos (MP4, GIF) and pictures (PNG) of a clip: offscreen MuJoCo, a camera that follows.

The camera keeps the azimuth, elevation and distance that frame the settled robot
(render.camera_for) and looks at the centre of mass, smoothed over FOLLOW_TAU_S and held at its
starting height, so the floor's checker shows the robot moving. Each frame carries the period,
the time since the modules began acting, each module's action (S HomeStop, R RightRotate,
L LeftRotate) and the last period's reward; the centre of mass's path is drawn on the floor.
A video starts at the first period (the settle phase is left out); a PNG is the clip's last frame.
Frames are drawn with 12.5 cm floor squares and haze far off (both keep GIFs small); a GIF has
one 96-colour palette and plays at 100 / round(100 / fps) frames a second (GIF delays are in
hundredths of a second).
"""

from __future__ import annotations

import copy
import math
import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from mjx_atron.sim.actions import ACTION_LETTERS
from mjx_atron.viz.record import Clip, ClipError, Frame, PeriodEnd, playback
from mjx_atron.viz.render import camera_for

FORMATS = (".mp4", ".gif", ".png")
DEFAULT_SIZE = {".gif": (480, 360), ".mp4": (640, 480), ".png": (640, 480)}
FOLLOW_TAU_S = 1.0  # s: time constant of the camera's smoothing
TRAIL_DT = 0.2  # s between points of the drawn path
TRAIL_POINTS = 1000  # the path drawn is at most this many points long (the latest ones)
TRAIL_RGBA = (1.0, 0.72, 0.08, 1.0)
MARK_RGB = (1.0, 0.92, 0.3)  # the hemispheres' marks (model.py)
TRAIL_WIDTH = 0.004  # m, radius of the path's capsules
FLOOR_TEXREPEAT = 4.0  # checker repeats a metre: 12.5 cm squares (fewer edges, smaller GIFs)
FOG_START, FOG_END = 1.2, 3.5  # fog from/to these multiples of the camera's distance
FOG_RGBA = (0.80, 0.83, 0.87, 1.0)
GIF_COLORS = 96  # one palette for the whole GIF
MAX_GIF_FRAMES = 3000  # Pillow holds a GIF's frames in memory: longer clips go to MP4


class GLStartError(RuntimeError):
    """The offscreen OpenGL context would not start."""


def _font(size: int):
    from PIL import ImageFont

    for name in ("DejaVuSans.ttf", "DejaVuSans-Bold.ttf"):
        try:
            return ImageFont.truetype(name, size)
        except OSError:
            pass
    return ImageFont.load_default(size=size)


class Overlay:
    """Writes the period, time, actions and last reward onto a frame."""

    def __init__(self, clip: Clip, width: int, height: int):
        self.clip = clip
        self.width = width
        self.size = max(10, int(round(height / 26)))
        self.font = _font(self.size)
        self.pad = max(3, self.size // 3)

    def lines(self, frame: Frame, last: PeriodEnd | None) -> list[str]:
        clip = self.clip
        elapsed = frame.time_ns / 1e9 - clip.config.settle_s
        name = clip.morph.name if clip.trial is None else f"{clip.morph.name} trial {clip.trial}"
        if frame.period < 0:
            head = f"{name}  settling  t {elapsed:+.1f} s"
        else:
            head = f"{name}  period {frame.period + 1}/{clip.n_periods}  t {elapsed:.1f} s"
        lines = [head]
        if last is not None:
            v = last.reward / clip.config.period_s
            text = f"period {last.index + 1} moved {last.reward:.3f} m, {v:.4f} m/s"
            if clip.recorded is not None:
                text += f" (re-sim {last.sim_reward:.3f} m)"
            lines.append(text)
        items = [
            f"{m.name} {ACTION_LETTERS[int(a)]}"
            for m, a in zip(clip.morph.modules, frame.action, strict=True)
        ]
        row = ""
        for item in items:
            trial = f"{row}   {item}" if row else item
            if row and self.font.getlength(trial) > self.width - 4 * self.pad:
                lines.append(row)
                row = item
            else:
                row = trial
        lines.append(row)
        return lines

    def draw(self, image: np.ndarray, frame: Frame, last: PeriodEnd | None) -> np.ndarray:
        from PIL import Image, ImageDraw

        img = Image.fromarray(image).convert("RGBA")
        layer = Image.new("RGBA", img.size, (0, 0, 0, 0))
        draw = ImageDraw.Draw(layer)
        lines = self.lines(frame, last)
        step = int(self.size * 1.25)
        box_w = max(draw.textlength(t, font=self.font) for t in lines) + 2 * self.pad
        box_h = step * len(lines) + 2 * self.pad
        draw.rectangle((0, 0, box_w, box_h), fill=(0, 0, 0, 150))
        for k, t in enumerate(lines):
            draw.text((self.pad, self.pad + k * step), t, font=self.font, fill=(255, 255, 255, 255))
        legend = "S HomeStop  R RightRotate  L LeftRotate"
        lw = draw.textlength(legend, font=self.font)
        if lw + 2 * self.pad <= 0.8 * img.size[0]:  # left out of tiny frames
            y = img.size[1] - step - self.pad
            draw.rectangle(
                (img.size[0] - lw - 2 * self.pad, y - self.pad, img.size[0], img.size[1]),
                fill=(0, 0, 0, 110),
            )
            draw.text(
                (img.size[0] - lw - self.pad, y), legend, font=self.font, fill=(235, 235, 235, 255)
            )
        return np.asarray(Image.alpha_composite(img, layer).convert("RGB"))


class FollowCamera:
    """Fixed azimuth, elevation and distance; looks at the smoothed centre of mass."""

    def __init__(self, robot, data, fps: float):

        self.cam = camera_for(robot, data, elevation=-28.0)
        self.z = float(data.subtree_com[0][2])
        self.lookat = np.array(data.subtree_com[0], np.float64)
        self.lookat[2] = self.z
        self.alpha = 1.0 - math.exp(-1.0 / (fps * FOLLOW_TAU_S))

    def update(self, data):
        target = np.array(data.subtree_com[0], np.float64)
        target[2] = self.z
        self.lookat += self.alpha * (target - self.lookat)
        self.cam.lookat[:] = self.lookat
        return self.cam


def _add_trail(scene, points: list[np.ndarray]) -> None:
    import mujoco

    for a, b in zip(points[:-1], points[1:], strict=True):
        if scene.ngeom >= scene.maxgeom:
            return
        if np.linalg.norm(b - a) < 1e-6:
            continue
        g = scene.geoms[scene.ngeom]
        mujoco.mjv_initGeom(
            g,
            mujoco.mjtGeom.mjGEOM_CAPSULE,
            np.zeros(3),
            np.zeros(3),
            np.eye(3).reshape(-1),
            np.asarray(TRAIL_RGBA, np.float32),
        )
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, TRAIL_WIDTH, a, b)
        scene.ngeom += 1


def render_frames(
    clip: Clip, fps: float, width: int, height: int, only_last: bool = False, progress=None
):
    """Yield the clip's frames (RGB uint8, height x width x 3) from its first period on; with
    only_last, simulate it all and yield the last frame only. progress(k) follows each period k.
    """
    import mujoco

    robot = clip.robot
    model = copy.copy(robot.mj_model)  # drawn with coarser floor squares; the physics is as is
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_MATERIAL, "floor")
    if floor >= 0:
        model.mat_texrepeat[floor] = FLOOR_TEXREPEAT
    renderer = None
    try:
        overlay = Overlay(clip, width, height)
        camera = None
        last = None
        trail: list[np.ndarray] = []
        last_trail_ns = None
        n_total = frame_count(clip, fps)
        for event in playback(clip, fps, include_settle=False):
            if isinstance(event, PeriodEnd):
                last = event
                if progress is not None:
                    progress(event.index)
                continue
            d = event.data
            if camera is None:
                camera = FollowCamera(robot, d, fps)
                # fade the far floor into haze (the GL context takes the fog at its start)
                extent = max(model.stat.extent, 1e-6)
                model.vis.map.fogstart = FOG_START * camera.cam.distance / extent
                model.vis.map.fogend = FOG_END * camera.cam.distance / extent
                model.vis.rgba.fog = FOG_RGBA
                try:
                    renderer = mujoco.Renderer(model, height, width, max_geom=TRAIL_POINTS + 2000)
                except Exception as e:  # noqa: BLE001 - any GL start-up failure
                    raise GLStartError(str(e) or type(e).__name__) from None
                renderer.scene.flags[mujoco.mjtRndFlag.mjRND_FOG] = 1
            cam = camera.update(d)
            com = np.array(d.subtree_com[0], np.float64)
            com[2] = 0.0015
            if last_trail_ns is None or event.time_ns - last_trail_ns >= TRAIL_DT * 1e9 - 1:
                trail.append(com)
                last_trail_ns = event.time_ns
                trail = trail[-TRAIL_POINTS:]
            if only_last and event.index < n_total - 1:
                continue
            renderer.update_scene(d, cam)
            _add_trail(renderer.scene, [*trail, com])
            yield overlay.draw(renderer.render(), event, last)
    finally:
        if renderer is not None:
            renderer.close()


def frame_count(clip: Clip, fps: float) -> int:
    dt = clip.robot.preset.timestep
    return (
        int(math.floor(clip.n_periods * clip.config.period_steps(clip.robot) * dt * fps + 1e-6)) + 1
    )


def _write_gif(frames, path: Path, fps: float) -> int:
    from PIL import Image

    palette = None
    images = []
    for rgb in frames:
        img = Image.fromarray(rgb)
        if palette is None:
            # one palette for the whole GIF, from the first frame and the path's colour
            swatch = np.zeros((16, rgb.shape[1], 3), np.uint8)
            swatch[:8] = (np.asarray(TRAIL_RGBA[:3]) * 255).astype(np.uint8)
            swatch[8:] = (np.asarray(MARK_RGB) * 255).astype(np.uint8)
            source = Image.fromarray(np.concatenate([rgb, swatch]))
            palette = source.quantize(colors=GIF_COLORS, method=Image.Quantize.MEDIANCUT)
        images.append(img.quantize(palette=palette, dither=Image.Dither.NONE))
    duration = max(20, int(round(100.0 / fps)) * 10)
    images[0].save(
        path, save_all=True, append_images=images[1:], duration=duration, loop=0, optimize=True
    )
    return len(images)


def _write_mp4(frames, path: Path, fps: float, width: int, height: int) -> int:
    try:
        import imageio_ffmpeg
    except ImportError:
        raise ClipError(
            "MP4 needs the imageio-ffmpeg package: pip install imageio-ffmpeg"
        ) from None
    writer = imageio_ffmpeg.write_frames(
        str(path),
        (width, height),
        fps=fps,
        codec="libx264",
        quality=7,
        macro_block_size=1,
        ffmpeg_log_level="error",
    )
    writer.send(None)
    n = 0
    try:
        for rgb in frames:
            writer.send(np.ascontiguousarray(rgb))
            n += 1
    finally:
        writer.close()
    return n


def check_render(clip: Clip, path: Path, fps: float, width: int, height: int) -> None:
    """Refuse what cannot be written before simulating anything."""
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ClipError(f"--out must end in .mp4, .gif or .png, not {path.name}")
    if suffix == ".mp4" and (width % 2 or height % 2):
        raise ClipError(f"MP4 needs an even width and height, not {width}x{height}")
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg

            imageio_ffmpeg.get_ffmpeg_exe()
        except (ImportError, RuntimeError) as e:
            raise ClipError(
                f"cannot write MP4 here (no ffmpeg: {e}); write a .gif instead"
            ) from None
    if suffix == ".gif" and frame_count(clip, fps) > MAX_GIF_FRAMES:
        raise ClipError(
            f"a GIF of {frame_count(clip, fps)} frames is too long (at most {MAX_GIF_FRAMES}); "
            "lower --fps or --minutes, or write an .mp4"
        )


def render_clip(
    clip: Clip, path, fps: float = 20.0, width: int = 640, height: int = 480, progress=None
) -> int:
    """Write the clip as .mp4, .gif or .png (by suffix; never overwrites). Returns frames written.

    MuJoCo picks its OpenGL backend (MUJOCO_GL) when it is imported; if the one here will not
    start, the rendering is retried in a subprocess with EGL, then with OSMesa.
    """
    path = Path(path)
    check_render(clip, path, fps, width, height)
    try:
        return _render_clip(clip, path, fps, width, height, progress)
    except GLStartError as e:
        errors = [f"{os.environ.get('MUJOCO_GL', 'glfw')}: {e}"]
    for gl in ("egl", "osmesa"):
        if gl == os.environ.get("MUJOCO_GL"):
            continue
        ok, out = _render_in_subprocess(gl, clip, path, fps, width, height)
        if ok:
            return int(out)
        errors.append(f"{gl}: {out}")
    raise ClipError("offscreen rendering failed (" + "; ".join(errors) + ")")


def _render_in_subprocess(gl: str, clip, path: Path, fps, width, height) -> tuple[bool, str]:
    env = dict(os.environ, MUJOCO_GL=gl, PYOPENGL_PLATFORM=gl)
    code = (
        "import pickle, sys; from mjx_atron.viz.video import _render_clip; "
        "a = pickle.load(open(sys.argv[1], 'rb')); print(_render_clip(*a))"
    )
    with tempfile.NamedTemporaryFile(suffix=".pickle") as spec:
        pickle.dump((clip, Path(path), fps, width, height), spec)
        spec.flush()
        result = subprocess.run(
            [sys.executable, "-c", code, spec.name], env=env, capture_output=True, text=True
        )
    if result.returncode != 0:
        return False, (result.stderr.strip().splitlines() or ["unknown error"])[-1]
    return True, result.stdout.split()[-1]


def _render_clip(clip: Clip, path: Path, fps, width: int, height: int, progress=None) -> int:
    suffix = path.suffix.lower()
    if suffix == ".png":
        from PIL import Image

        (image,) = render_frames(clip, fps, width, height, True, progress)
        with open(path, "xb") as f:
            Image.fromarray(image).save(f, format="PNG")
        return 1
    frames = render_frames(clip, fps, width, height, progress=progress)
    tmp = path.with_name(f".{path.name}.part{os.getpid()}{suffix}")
    try:
        if suffix == ".gif":
            n = _write_gif(frames, tmp, fps)
        else:
            n = _write_mp4(frames, tmp, fps, width, height)
        if path.exists():
            raise ClipError(f"{path} appeared while rendering; the video is left in {tmp}")
        os.replace(tmp, path)
    finally:
        if tmp.exists() and not path.exists():
            tmp.unlink()
    return n

"""Offscreen pictures of robots with MuJoCo's renderer (EGL, or OSMesa where EGL is missing)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from mjx_atron.core.trial import TrialConfig
from mjx_atron.sim.native import NativeSim


def camera_for(robot, data, elevation: float = -30.0):
    """A camera that frames the whole robot, looking across its longest horizontal extent."""
    import mujoco

    cam = mujoco.MjvCamera()
    points = data.geom_xpos[robot.hemisphere_geoms]
    centre = points.mean(axis=0)
    cam.lookat[:] = centre
    cam.distance = 2.4 * np.linalg.norm(points - centre, axis=1).max() + 0.4
    xy = points[:, :2] - centre[:2]
    _, vecs = np.linalg.eigh(xy.T @ xy + 1e-9 * np.eye(2))
    long_axis = vecs[:, -1]
    cam.azimuth = float(np.degrees(np.arctan2(long_axis[1], long_axis[0]))) + 60.0
    cam.elevation = elevation
    return cam


def _frame(robot, data, width: int, height: int):
    import mujoco

    renderer = mujoco.Renderer(robot.mj_model, height, width)
    try:
        cam = camera_for(robot, data)
        renderer.update_scene(data, cam)
        return renderer.render().copy()
    finally:
        renderer.close()


def robot_image(robot, width: int = 960, height: int = 720) -> np.ndarray:
    """The robot as assembled, after settling on the floor with every module at home (RGB)."""
    sim = NativeSim(robot, TrialConfig()).settle()
    return _frame(robot, sim.data, width, height)


def save_png(image: np.ndarray, path: Path) -> None:
    from PIL import Image

    Image.fromarray(image).save(path)


def render_robot_png(robot, path: Path, width: int = 960, height: int = 720) -> None:
    """Write a picture of the robot; if EGL cannot start here, render once more in OSMesa. A
    failure to write the file is the OSError of the write, not a rendering error.
    """
    try:
        image = robot_image(robot, width, height)
    except Exception as first:  # noqa: BLE001 - any GL start-up failure: try the other backend
        if os.environ.get("MUJOCO_GL") == "osmesa":
            raise RuntimeError(f"offscreen rendering failed: {first}") from None
        image = _image_in_osmesa(robot, width, height)
    save_png(image, path)


def _image_in_osmesa(robot, width: int, height: int) -> np.ndarray:
    """robot_image in a child process that starts OSMesa (a GL backend is fixed per process)."""
    env = dict(os.environ, MUJOCO_GL="osmesa", PYOPENGL_PLATFORM="osmesa")
    code = (
        "import sys, json, numpy as np; from mjx_atron.sim.model import build_robot; "
        "from mjx_atron.sim.morphology import parse_morphology; "
        "from mjx_atron.viz.render import robot_image; "
        "m = parse_morphology(json.loads(sys.argv[1])); r = build_robot(m, sys.argv[2]); "
        "np.save(sys.argv[5], robot_image(r, int(sys.argv[3]), int(sys.argv[4])))"
    )
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "image.npy"
        args = [json.dumps(robot.morph.to_dict()), robot.preset.name, str(width), str(height),
                str(out)]  # fmt: skip
        result = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True,
                                text=True)  # fmt: skip
        if result.returncode != 0:
            last = (result.stderr.strip().splitlines() or ["unknown error"])[-1]
            raise RuntimeError(f"offscreen rendering failed with EGL and OSMesa: {last}")
        return np.load(out)

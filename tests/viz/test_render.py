"""`mjx-atron render`: GIF, PNG and MP4 files rendered offscreen on the CPU, then looked at."""

import numpy as np
import pytest
from cli_helpers import assert_usage_error, cli, cli_inline
from PIL import Image

CLIP = ["--robot", "two-wheeler", "--controller", "LRL", "--period", "1", "--physics", "ussr2008"]


def assert_shows_the_robot(rgb: np.ndarray):
    """Not blank, and the north (blue) and south (red) hemispheres' colours are in it."""
    rgb = rgb.astype(int)
    assert rgb.std() > 20
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    blue = (b > r + 60) & (b > g + 30)
    red = (r > b + 80) & (r > g + 50)
    assert blue.mean() > 0.003, blue.mean()
    assert red.mean() > 0.003, red.mean()
    # the overlay: white text on its dark box in the top-left corner
    corner = rgb[: rgb.shape[0] // 8, : rgb.shape[1] // 3]
    assert (corner.min(axis=-1) > 200).any() and (corner.max(axis=-1) < 110).any()


def test_gif_of_a_short_clip(tmp_path):
    out = tmp_path / "clip.gif"
    r = cli("render", *CLIP, "--minutes", 2 / 60, "--fps", 5, "--size", "160x120", "--out", out)
    assert r.returncode == 0, r.stderr
    assert "11 frames" in r.stdout
    gif = Image.open(out)
    assert gif.size == (160, 120)
    assert gif.n_frames == 11  # 2 periods of 1 s at 5 fps, both ends included
    assert gif.info["duration"] == 200 and gif.info["loop"] == 0
    frames = []
    for k in range(gif.n_frames):
        gif.seek(k)
        frames.append(np.asarray(gif.convert("RGB")))
    for f in frames:
        assert_shows_the_robot(f)
    assert np.abs(frames[0].astype(int) - frames[-1]).mean() > 1  # it moves


def test_png_is_the_last_frame(tmp_path):
    out = tmp_path / "end.png"
    r = cli("render", *CLIP, "--minutes", 2 / 60, "--size", "200x150", "--out", out)
    assert r.returncode == 0, r.stderr
    img = Image.open(out)
    assert img.size == (200, 150) and img.mode == "RGB"
    assert_shows_the_robot(np.asarray(img))


def test_mp4(tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "clip.mp4"
    r = cli("render", *CLIP, "--minutes", 1 / 60, "--fps", 10, "--size", "160x120", "--out", out)
    assert r.returncode == 0, r.stderr
    assert out.read_bytes()[4:8] == b"ftyp"
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = next(reader)
    assert tuple(meta["size"]) == (160, 120)
    frames = [np.frombuffer(f, np.uint8).reshape(120, 160, 3) for f in reader]
    assert len(frames) == 11
    assert_shows_the_robot(frames[-1])
    assert not list(tmp_path.glob(".*part*"))  # no leftovers


@pytest.mark.parametrize(
    "args, words",
    [
        (["--out", "x.avi"], [".mp4, .gif or .png"]),
        (["--size", "161x120", "--out", "x.mp4"], ["even"]),
        (["--size", "big", "--out", "x.gif"], ["--size"]),
        (["--fps", "200", "--out", "x.gif"], ["--fps", "100"]),
        (["--minutes", "600", "--out", "x.gif"], ["GIF", "frames"]),
    ],
)
def test_render_bad_input_is_one_line(tmp_path, args, words):
    args = [tmp_path / a if a.startswith("x.") else a for a in args]
    assert_usage_error(cli_inline("render", *CLIP, *args), *words)
    assert not list(tmp_path.iterdir())


def test_render_never_overwrites(tmp_path):
    out = tmp_path / "old.png"
    out.write_bytes(b"keep me")
    assert_usage_error(cli_inline("render", *CLIP, "--out", out), "exists")
    assert out.read_bytes() == b"keep me"

"""Animations: frames that show the run, GIF through pillow, MP4 only with ffmpeg."""

from __future__ import annotations

import dataclasses
import shutil

import numpy as np
import pytest
from PIL import Image

import usvhunt
from usvhunt import ConfigError, animation
from usvhunt.cli import main
from usvhunt.scenario import scenario_to_toml

from ._artifacts import keep


@pytest.fixture(scope="module")
def result():
    sc = dataclasses.replace(usvhunt.get_scenario("paper-constant"), t_final=6.0)
    return usvhunt.simulate(sc)


def test_gif_frames_show_the_run(result, tmp_path):
    calls = []
    out = animation.animate(
        result, tmp_path / "run.gif", fps=2, speed=1.0, size=320,
        progress=lambda done, total: calls.append((done, total)),
    )  # fmt: skip
    assert out == tmp_path / "run.gif"
    assert [p.name for p in tmp_path.iterdir()] == ["run.gif"]  # no temporary left over
    with Image.open(out) as gif:
        assert gif.n_frames == 13  # 6 s at 1 s/s and 2 fps, both ends included
        assert gif.size == (320, 320)
        gif.seek(0)
        first = np.asarray(gif.convert("RGB"))
        gif.seek(gif.n_frames - 1)
        last = np.asarray(gif.convert("RGB"))
    assert calls[-1] == (13, 13) and len(calls) == 13
    assert (first != last).any(axis=-1).mean() > 0.005  # the vessels moved
    for name, frame in (("anim_first.png", first), ("anim_last.png", last)):
        Image.fromarray(frame).save(tmp_path / name)
        keep(tmp_path / name)
    # Each hunter's colour is on the frame (tab10: blue, orange, green), and the invader red.
    for rgb in ((31, 119, 180), (255, 127, 14), (44, 160, 44), (214, 39, 40)):
        assert np.any(np.all(np.abs(last.astype(int) - rgb) < 60, axis=-1)), rgb


def test_frame_clock_and_ring(result):
    frames = list(animation.render_frames(result, fps=1, speed=6.0, size=200))
    assert len(frames) == 2 and frames[0].shape == (200, 200, 3)
    assert frames[0].dtype == np.uint8


def test_mp4_falls_back_to_gif_without_ffmpeg(result, tmp_path, monkeypatch):
    monkeypatch.setattr(animation.shutil, "which", lambda name: None)
    out = animation.animate(result, tmp_path / "run.mp4", fps=2, speed=3.0, size=128)
    assert out.suffix == ".gif" and out.exists() and not (tmp_path / "run.mp4").exists()


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg not installed")
def test_mp4_with_ffmpeg(result, tmp_path):
    out = animation.animate(result, tmp_path / "run.mp4", fps=4, speed=2.0, size=128)
    assert out.suffix == ".mp4" and out.read_bytes()[4:8] == b"ftyp"


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [({"fps": 0}, "fps"), ({"speed": -1.0}, "speed"), ({"size": 10}, "size")],
)
def test_bad_options_name_the_field(result, tmp_path, kwargs, field):
    with pytest.raises(ConfigError, match=field):
        animation.animate(result, tmp_path / "x.gif", **kwargs)
    with pytest.raises(ConfigError, match=r"\.gif or \.mp4"):
        animation.animate(result, tmp_path / "x.avi")


def test_cli_animate(result, tmp_path, capsys):
    path = tmp_path / "short.toml"
    path.write_text(scenario_to_toml(result.scenario))
    out = tmp_path / "cli.gif"
    assert main(["animate", str(path), "--out", str(out), "--fps", "2", "--speed", "3"]) == 0
    assert "wrote" in capsys.readouterr().out
    with Image.open(out) as gif:
        assert gif.n_frames == 5
    assert main(["animate", str(path), "--out", str(tmp_path / "x.webm")]) == 2
    assert "--out" in capsys.readouterr().err


def test_cli_progress_bar(monkeypatch, capsys):
    from usvhunt import cli

    monkeypatch.setattr(cli.sys.stderr, "isatty", lambda: False)
    assert cli._progress_bar("frames") is None
    monkeypatch.setattr(cli.sys.stderr, "isatty", lambda: True)
    bar = cli._progress_bar("frames")
    for done in range(1, 5):
        bar(done, 4)
    err = capsys.readouterr().err
    assert err.endswith("frames [" + "#" * 30 + "] 4/4\n") and err.count("\r") == 4

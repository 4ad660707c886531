"""Animations of a run: vessel outlines, trails, the target ring and a clock.

:func:`render_scene` draws one frame as an RGB array (the environments' ``render`` uses it
too); :func:`animate` writes a whole :class:`~usvhunt.simulation.SimulationResult` as a GIF
(through pillow) or, when ``ffmpeg`` is on the PATH, as an MP4. Frames are drawn with
matplotlib's Agg canvas directly, so no display and no pyplot backend are involved.
Progress is reported to an optional callback; nothing here prints.
"""

from __future__ import annotations

import math
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon

from .errors import ConfigError, check_integer, check_positive
from .output import atomic_path
from .plots import INVADER_COLOR, _colors, hull_outline
from .scenario import Scenario

#: Suffixes :func:`animate` writes.
FORMATS = (".gif", ".mp4")
Progress = Callable[[int, int], None]


def _hunter_colors(n: int) -> list:
    """Hunter colours: tab10 without its red (the invader's colour) up to 9 hunters."""
    if n > 9:
        return _colors(n)
    cmap = colormaps["tab10"]
    return [cmap(i) for i in (0, 1, 2, 4, 5, 6, 7, 8, 9)[:n]]


def _limits(points: np.ndarray, margin: float) -> tuple[float, float, float, float]:
    """A square (xmin, xmax, ymin, ymax) around ``points`` (..., 2) plus ``margin`` [m]."""
    pts = np.asarray(points).reshape(-1, 2)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if pts.size == 0:
        pts = np.zeros((1, 2))
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre = 0.5 * (lo + hi)
    half = 0.5 * float(np.max(hi - lo)) + margin
    return centre[0] - half, centre[0] + half, centre[1] - half, centre[1] + half


def _draw(ax, scenario: Scenario, t: float, now: np.ndarray, trail: np.ndarray, limits) -> None:
    """Draw one frame on ``ax``.

    ``now`` (N+1, 3) poses (hunters, then invader), ``trail`` (K, N+1, 3) the recent poses,
    ``limits`` (xmin, xmax, ymin, ymax) [m].
    """
    n = scenario.n_hunters
    colors = _hunter_colors(n)
    xmin, xmax, ymin, ymax = limits
    scale = max((xmax - xmin) / 30.0, 0.3) / 0.9
    px, py, ppsi = now[-1]
    radii = sorted({h.l_d for h in scenario.hunters})
    for radius in radii:
        ax.add_patch(Circle((px, py), radius, fill=False, ls="--", color="0.45", lw=1))
    slots = scenario.assigned_slots() + scenario.ring_rate * t
    for i in range(n):
        l_d = scenario.hunters[i].l_d
        sx, sy = px - l_d * math.cos(slots[i]), py - l_d * math.sin(slots[i])
        ax.plot(sx, sy, "x", color=colors[i], ms=7, mew=2)
        ax.plot(
            trail[:, i, 0], trail[:, i, 1], color=colors[i], lw=1.2, alpha=0.8,
            label=f"hunter {i}",
        )  # fmt: skip
        x, y, psi = now[i]
        ax.add_patch(Polygon(hull_outline(x, y, psi, scale), fc=colors[i], ec="k", lw=0.6))
    ax.plot(
        trail[:, -1, 0], trail[:, -1, 1], color=INVADER_COLOR, lw=1.8, alpha=0.8, label="invader"
    )
    ax.add_patch(Polygon(hull_outline(px, py, ppsi, scale), fc=INVADER_COLOR, ec="k", lw=0.6))
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(scenario.name, fontsize="medium")
    handles, _ = ax.get_legend_handles_labels()
    handles += [
        Line2D([], [], marker="x", ls="", color="0.3", mew=2, label="slot"),
        Line2D([], [], ls="--", color="0.45", label="target ring"),
    ]
    ax.legend(handles=handles, loc="upper right", fontsize="x-small", framealpha=0.85)
    ax.text(
        0.02, 0.97, f"t = {t:6.1f} s", transform=ax.transAxes, va="top", family="monospace",
        bbox={"fc": "white", "ec": "0.6", "alpha": 0.85},
    )  # fmt: skip


def _figure(size: int, dpi: int = 100):
    fig = Figure(figsize=(size / dpi, size / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    # Fixed margins in pixels (tick labels do not scale with the frame).
    left, bottom, right, top = 64 / size, 44 / size, 12 / size, 28 / size
    ax = fig.add_axes((left, bottom, 1.0 - left - right, 1.0 - bottom - top))
    return fig, canvas, ax


def _rgb(canvas: FigureCanvasAgg) -> np.ndarray:
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()


def render_scene(
    scenario: Scenario,
    t: float,
    now: np.ndarray,
    trail: np.ndarray,
    *,
    size: int = 480,
    limits: tuple[float, float, float, float] | None = None,
) -> np.ndarray:
    """One frame as an RGB image, uint8 (size, size, 3).

    ``now`` (N+1, 3): x [m], y [m], ψ [rad] of each hunter, then of the invader;
    ``trail`` (K, N+1, 3): earlier poses drawn as paths; ``t`` [s] the clock. ``limits``
    (xmin, xmax, ymin, ymax) [m] defaults to a square around the vehicles and the ring.
    """
    if limits is None:
        ring = max(h.l_d for h in scenario.hunters)
        limits = _limits(np.concatenate([now[:, :2], trail[..., :2].reshape(-1, 2)]), ring + 1.0)
    _, canvas, ax = _figure(size)
    _draw(ax, scenario, t, now, trail, limits)
    return _rgb(canvas)


def frame_times(t_final: float, *, fps: float, speed: float) -> np.ndarray:
    """Simulated times [s] of the frames: ``speed`` simulated seconds per second of video."""
    n = max(2, math.floor(t_final * fps / speed) + 1)
    return np.linspace(0.0, t_final, n)


def render_frames(
    result,
    *,
    fps: float = 15.0,
    speed: float = 10.0,
    trail: float = 30.0,
    size: int = 480,
    progress: Progress | None = None,
):
    """Yield the frames of ``result`` as RGB arrays (size, size, 3), uint8.

    ``speed`` simulated seconds per video second, ``fps`` frames per video second,
    ``trail`` seconds of path behind each vessel; ``progress(done, total)`` after each frame.
    """
    check_positive("fps", fps)
    check_positive("speed", speed)
    check_positive("trail", trail)
    check_integer("size", size, 64)  # pixels
    sc = result.scenario
    poses = np.concatenate([result.hunters[..., :3], result.invader[:, None, :3]], axis=1)
    ring = max(h.l_d for h in sc.hunters)
    limits = _limits(poses[..., :2], ring + 1.0)
    times = frame_times(float(result.time[-1]), fps=fps, speed=speed)
    idx = np.searchsorted(result.time, times - 1e-9).clip(0, result.time.size - 1)
    _, canvas, ax = _figure(size)
    for done, k in enumerate(idx, start=1):
        ax.clear()
        first = np.searchsorted(result.time, result.time[k] - trail)
        _draw(ax, sc, float(result.time[k]), poses[k], poses[first : k + 1], limits)
        yield _rgb(canvas)
        if progress is not None:
            progress(done, idx.size)


def ffmpeg_available() -> bool:
    """Whether an ``ffmpeg`` executable is on the PATH (needed for MP4)."""
    return shutil.which("ffmpeg") is not None


def animate(
    result,
    out: str | Path,
    *,
    fps: float = 15.0,
    speed: float = 10.0,
    trail: float = 30.0,
    size: int = 480,
    progress: Progress | None = None,
) -> Path:
    """Write ``result`` as an animation to ``out`` (``.gif`` or ``.mp4``) atomically.

    An ``.mp4`` needs ffmpeg on the PATH; without it the animation is written as a GIF
    beside it (same name, ``.gif``). Returns the path written. Options as in
    :func:`render_frames`.
    """
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise ConfigError(f"out: animation file must end in .gif or .mp4, got {str(out)!r}")
    if suffix == ".mp4" and not ffmpeg_available():
        out = out.with_suffix(".gif")
        suffix = ".gif"
    if suffix == ".mp4" and size % 2:
        raise ConfigError(f"size must be even for MP4 (H.264), got {size!r}")
    frames = render_frames(result, fps=fps, speed=speed, trail=trail, size=size, progress=progress)
    if suffix == ".mp4":
        _write_mp4(frames, out, fps=fps, size=size)
    else:
        _write_gif(frames, out, fps=fps)
    return out


def _save_gif(frames, target, *, fps: float) -> None:
    """Quantise RGB ``frames`` to 128 colours and save them as a looping GIF to ``target``."""
    from PIL import Image

    images = [Image.fromarray(f).quantize(colors=128, dither=Image.Dither.NONE) for f in frames]
    images[0].save(
        target, format="GIF", save_all=True, append_images=images[1:],
        duration=round(1000.0 / fps), loop=0,
    )  # fmt: skip


def _write_gif(frames, out: Path, *, fps: float) -> None:
    with atomic_path(out) as tmp:
        _save_gif(frames, tmp, fps=fps)


def _write_mp4(frames, out: Path, *, fps: float, size: int) -> None:
    with atomic_path(out) as tmp:
        cmd = [
            "ffmpeg", "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
            "-s", f"{size}x{size}", "-r", f"{fps:g}", "-i", "-", "-an", "-vcodec", "libx264",
            "-pix_fmt", "yuv420p", "-f", "mp4", str(tmp),
        ]  # fmt: skip
        proc = subprocess.Popen(cmd, stdin=subprocess.PIPE, stderr=subprocess.PIPE)
        try:
            for frame in frames:
                proc.stdin.write(frame.tobytes())
        finally:
            proc.stdin.close()
            err = proc.stderr.read().decode(errors="replace")
            code = proc.wait()
        if code != 0:
            raise ConfigError(f"ffmpeg failed writing {str(out)!r} (exit {code}): {err.strip()}")


def gif_bytes(result, **options) -> bytes:
    """The animation of ``result`` as GIF bytes (for embedding); options of :func:`animate`."""
    import io

    buf = io.BytesIO()
    _save_gif(render_frames(result, **options), buf, fps=options.get("fps", 15.0))
    return buf.getvalue()

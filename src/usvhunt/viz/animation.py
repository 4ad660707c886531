"""Animations of a run: vessel outlines, trails, the target ring and a clock.

:func:`render_scene` draws one frame as an RGB array (the environments' ``render`` uses it
too); :func:`animate` writes a whole :class:`~usvhunt.simulation.SimulationResult` as a GIF
(through pillow) or, when ``ffmpeg`` is on the PATH, as an MP4. Frames are drawn with
matplotlib's Agg canvas directly, so no display and no pyplot backend are involved.
Progress is reported to an optional callback; nothing here prints.

The view follows the action (:func:`frame_views`): each frame's square contains every
vehicle and the target ring, and its centre and size change smoothly, so a run that
ends in a tight ring fills the frame at the end instead of a corner of it. GIF frame
delays are whole centiseconds, so :func:`gif_durations` spreads the rounding over the
frames and the animation plays at the requested fps on average (15 fps: 70, 60, 70 ms…).
"""

from __future__ import annotations

import math
import shutil
import subprocess
from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Polygon

from ..errors import ConfigError, check_integer, check_positive
from ..output import atomic_path
from ..scenario import Scenario
from .plots import INVADER_COLOR, hull_outline, hunter_styles, polar_angle, range_and_bearing

#: Suffixes :func:`animate` writes.
FORMATS = (".gif", ".mp4")
#: The drawing rate :func:`check_animation_size` assumes for its time estimate [frames/s],
#: a deliberately high figure (a 480 px frame takes 20-40 ms on one core): an animation
#: refused for its time would take longer still.
FRAMES_PER_SECOND = 100.0
Progress = Callable[[int, int], None]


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


def _moving(values: np.ndarray, half: int, reduce) -> np.ndarray:
    """``reduce`` (np.mean or np.max) over a window of ±``half`` frames along axis 0."""
    pad = np.concatenate([np.repeat(values[:1], half, 0), values, np.repeat(values[-1:], half, 0)])
    windows = np.lib.stride_tricks.sliding_window_view(pad, 2 * half + 1, axis=0)
    return reduce(windows, axis=-1)


def frame_views(
    positions: np.ndarray, ring: float, *, smooth: int, margin: float = 1.0, pad: float = 0.08
) -> np.ndarray:
    """Square views (xmin, xmax, ymin, ymax) [m] that follow the vehicles, shape (F, 4).

    ``positions`` (F, N+1, 2): x, y [m] of each hunter, then of the invader, at each frame;
    ``ring`` [m] the largest slot radius (the ring around the invader is kept in view);
    ``smooth`` the half-width in frames of the smoothing window. Each view contains every
    vehicle and the ring with ``margin`` [m] plus ``pad`` of its half-size to spare: the
    centre is a moving average of the vehicles' bounding-box centres, and the half-size a
    moving average of the running maximum (both over ±``smooth`` frames) of the half-size
    each frame needs about that centre. Every window of the average holds the frame's own
    need, so the average never drops below it: smooth, and nothing leaves the view.
    """
    pos = np.asarray(positions, dtype=np.float64)
    pos = np.where(np.isfinite(pos), pos, pos[:, -1:, :])  # a lost vehicle: ignore it
    inv = pos[:, -1, :]
    lo = np.minimum(pos.min(axis=1), inv - ring)
    hi = np.maximum(pos.max(axis=1), inv + ring)
    centre = _moving(0.5 * (lo + hi), smooth, np.mean)
    need = np.maximum(centre - lo, hi - centre).max(axis=1)
    need = need * (1.0 + pad) + margin
    half = _moving(_moving(need, smooth, np.max), smooth, np.mean)
    return np.stack(
        [centre[:, 0] - half, centre[:, 0] + half, centre[:, 1] - half, centre[:, 1] + half],
        axis=1,
    )


def gif_durations(n_frames: int, fps: float) -> list[int]:
    """Per-frame GIF delays [ms], multiples of 10 (GIF stores centiseconds).

    Frame k ends at round((k + 1)·100/fps) cs, so the delays alternate where 1000/fps is
    not a multiple of 10 (15 fps: 70, 60, 70, 70, 60, 70 … ms) and the cumulative time never
    drifts more than 5 ms from k·1000/fps.
    """
    ends = np.round(np.arange(1, n_frames + 1) * 100.0 / fps).astype(int)
    return (np.diff(ends, prepend=0) * 10).tolist()


#: Fastest GIF frame rate: 2 cs per frame (browsers slow shorter delays to 100 ms).
GIF_MAX_FPS = 50.0


def _check_gif_fps(fps: float) -> None:
    check_positive("fps", fps)
    if fps > GIF_MAX_FPS:
        raise ConfigError(
            f"fps: a GIF plays at most {GIF_MAX_FPS:g} frames per second (delays are whole "
            f"centiseconds and browsers slow delays under 20 ms), got {fps!r}; use .mp4"
        )


def _legend_handles(n: int) -> list:
    styles = hunter_styles(n)
    return [
        Line2D([], [], color=INVADER_COLOR, lw=1.8, label="invader"),
        *(Line2D([], [], lw=1.4, **styles[i], label=f"hunter {i}") for i in range(n)),
        Line2D([], [], marker="x", ls="", color="0.3", mew=2, label="slot"),
        Line2D([], [], ls="--", color="0.45", label="target ring"),
    ]


#: Smallest frame [px]; frames under LEGEND_MIN_SIZE have no legend (it would not be legible).
MIN_SIZE, LEGEND_MIN_SIZE = 128, 200


def _legend_layout(n: int, size: int) -> tuple[int, int]:
    """Columns and rows of the legend strip under the axes for ``n`` hunters (0 rows: none)."""
    ncol = max(2, min(6, size // 110))
    return ncol, (math.ceil((n + 3) / ncol) if size >= LEGEND_MIN_SIZE else 0)


def _draw(ax, scenario: Scenario, t: float, now: np.ndarray, trail: np.ndarray, limits) -> None:
    """Draw one frame on ``ax``.

    ``now`` (N+1, 3) poses (hunters, then invader), ``trail`` (K, N+1, 3) the recent poses,
    ``limits`` (xmin, xmax, ymin, ymax) [m]. The clock is in the title and the legend in a
    strip under the axes, so neither covers a vessel.
    """
    n = scenario.n_hunters
    styles = hunter_styles(n)
    xmin, xmax, ymin, ymax = limits
    scale = max((xmax - xmin) / 30.0, 0.3) / 0.9  # hulls keep their size on screen
    px, py, ppsi = now[-1]
    radii = sorted({h.l_d for h in scenario.hunters})
    for radius in radii:
        ax.add_patch(Circle((px, py), radius, fill=False, ls="--", color="0.45", lw=1))
    slots = scenario.assigned_slots() + scenario.ring_rate * t
    for i in range(n):
        color = styles[i]["color"]
        l_d = scenario.hunters[i].l_d
        sx, sy = px - l_d * math.cos(slots[i]), py - l_d * math.sin(slots[i])
        ax.plot(sx, sy, "x", color=color, ms=7, mew=2)
        ax.plot(trail[:, i, 0], trail[:, i, 1], color=color, ls=styles[i]["ls"], lw=1.2, alpha=0.8)
        x, y, psi = now[i]
        ax.add_patch(Polygon(hull_outline(x, y, psi, scale), fc=color, ec="k", lw=0.6))
    ax.plot(trail[:, -1, 0], trail[:, -1, 1], color=INVADER_COLOR, lw=1.8, alpha=0.8)
    ax.add_patch(Polygon(hull_outline(px, py, ppsi, scale), fc=INVADER_COLOR, ec="k", lw=0.6))
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.set_xlabel("x [m]", labelpad=1)
    ax.set_ylabel("y [m]")
    fig = ax.figure
    size = round(fig.get_figheight() * fig.dpi)  # the frame's height: its width with a polar panel
    ax.set_title(
        f"{scenario.name}  t = {t:6.1f} s", family="monospace",
        fontsize="medium" if size >= 400 else "x-small",
    )  # fmt: skip
    ncol, rows = _legend_layout(n, size)
    if rows == 0:
        return
    # Anchored in figure pixels under the x label, whatever the axes' height.
    top = ax.get_position().y0 - 34 / size
    ax.legend(
        handles=_legend_handles(n), loc="upper center", bbox_to_anchor=(0.5, top),
        bbox_transform=fig.transFigure, ncol=ncol, fontsize="x-small", frameon=False,
        borderaxespad=0.0, handlelength=1.6, columnspacing=1.0,
    )  # fmt: skip


def _draw_polar(
    pax, scenario: Scenario, t: float, now: np.ndarray, trail: np.ndarray, rmax: float
) -> None:
    """Draw the invader-frame panel of one frame on the polar axes ``pax``.

    Range radial [m] up to ``rmax``, the polar angle about the invader (earth axes, as
    :func:`usvhunt.viz.plots.plot_invader_frame`); ``now`` and ``trail`` as in
    :func:`_draw`. The desired ring dashed, each hunter's slot a cross.
    """
    n = scenario.n_hunters
    styles = hunter_styles(n)
    r_now, a_now = range_and_bearing(now[:n, :2], now[-1, :2])
    r_tr, a_tr = range_and_bearing(trail[:, :n, :2], trail[:, -1, :2])
    theta = polar_angle(a_tr)
    circle = np.linspace(0.0, 2.0 * np.pi, 181)
    for radius in sorted({h.l_d for h in scenario.hunters}):
        pax.plot(circle, np.full_like(circle, radius), ls="--", color="0.45", lw=1)
    slots = scenario.assigned_slots() + scenario.ring_rate * t
    for i in range(n):
        color = styles[i]["color"]
        pax.plot(slots[i] + math.pi, scenario.hunters[i].l_d, "x", color=color, ms=7, mew=2)
        pax.plot(theta[:, i], r_tr[:, i], color=color, ls=styles[i]["ls"], lw=1.2, alpha=0.8)
        pax.plot(a_now[i] + math.pi, r_now[i], "o", color=color, mec="k", mew=0.6, ms=6)
    pax.plot(0.0, 0.0, "*", color=INVADER_COLOR, mec="k", mew=0.5, ms=11)
    pax.set_rlim(0.0, rmax)
    pax.tick_params(labelsize="x-small")
    pax.set_title("invader frame: range [m], angle", fontsize="small")


def _figure(size: int, n_hunters: int, dpi: int = 100, polar: bool = False):
    """The frame's figure, canvas and world axes (and, ``polar``, the invader-frame axes).

    A frame is ``size`` × ``size`` pixels, or 2·``size`` × ``size`` with the polar panel
    on the right.
    """
    width = 2 * size if polar else size
    fig = Figure(figsize=(width / dpi, size / dpi), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    # Fixed margins in pixels (tick labels do not scale with the frame); the legend strip
    # under the x label grows with the number of hunters.
    _, rows = _legend_layout(n_hunters, size)
    bottom_px = 50 + 12 * rows
    left, bottom, right, top = 56 / width, bottom_px / size, 12 / width, 24 / size
    half = size / width  # the world view's share of the width
    ax = fig.add_axes((left, bottom, half - left - right, 1.0 - bottom - top))
    if not polar:
        return fig, canvas, ax
    pad, title = 40 / width, 36 / size  # room for the angle labels and the panel's title
    height = 1.0 - bottom - top - title
    pax = fig.add_axes((half + pad, bottom, half - 2 * pad, height), projection="polar")
    return fig, canvas, (ax, pax)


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
        limits = frame_views(now[None, :, :2], ring, smooth=0)[0]
    _, canvas, ax = _figure(size, scenario.n_hunters)
    _draw(ax, scenario, t, now, trail, limits)
    return _rgb(canvas)


def frame_count(t_final: float, *, fps: float, speed: float) -> int:
    """How many frames :func:`frame_times` gives, without making them (at most 10¹⁸)."""
    n = t_final * fps / speed  # may overflow to inf for a tiny speed
    return max(2, math.floor(min(n, 1e18)) + 1)


def frame_times(t_final: float, *, fps: float, speed: float) -> np.ndarray:
    """Simulated times [s] of the frames: ``speed`` simulated seconds per second of video."""
    return np.linspace(0.0, t_final, frame_count(t_final, fps=fps, speed=speed))


def polar_limits(result, idx: np.ndarray, *, smooth: int) -> np.ndarray:
    """Radial limits [m] of the polar panel at the frames ``idx``, shape (F,).

    Each frame needs the largest hunter range and 1.2 × the largest slot radius; the limit
    is a moving average of the running maximum of that need over ±``smooth`` frames (as
    :func:`frame_views`), so it changes smoothly and no hunter leaves the panel.
    """
    ring = max(h.l_d for h in result.scenario.hunters)
    rng, _ = range_and_bearing(result.hunters[idx, :, :2], result.invader[idx, :2])
    rng = np.where(np.isfinite(rng), rng, 0.0)
    need = np.maximum(rng.max(axis=1), 1.2 * ring) * 1.05
    return _moving(_moving(need, smooth, np.max), smooth, np.mean)


def frame_plan(
    result, *, fps: float = 15.0, speed: float = 10.0, view: str = "follow"
) -> tuple[np.ndarray, np.ndarray]:
    """Sample indices (F,) into ``result.time`` and views (F, 4) [m] of the frames.

    ``view="follow"``: :func:`frame_views` smoothed over ±1 s of video; ``"fixed"``: one
    square around the whole run for every frame.
    """
    check_positive("fps", fps)
    check_positive("speed", speed)
    if view not in ("follow", "fixed"):
        raise ConfigError(f"view must be 'follow' or 'fixed', got {view!r}")
    sc = result.scenario
    ring = max(h.l_d for h in sc.hunters)
    times = frame_times(float(result.time[-1]), fps=fps, speed=speed)
    idx = np.searchsorted(result.time, times - 1e-9).clip(0, result.time.size - 1)
    positions = np.concatenate([result.hunters[..., :2], result.invader[:, None, :2]], axis=1)
    if view == "fixed":
        whole = np.array(_limits(positions, ring + 1.0))
        return idx, np.repeat(whole[None], idx.size, axis=0)
    return idx, frame_views(positions[idx], ring, smooth=max(1, round(fps)))


def render_frames(
    result,
    *,
    fps: float = 15.0,
    speed: float = 10.0,
    trail: float = 30.0,
    size: int = 480,
    view: str = "follow",
    polar: bool = False,
    progress: Progress | None = None,
):
    """Yield the frames of ``result`` as RGB arrays (size, size, 3), uint8.

    ``speed`` simulated seconds per video second, ``fps`` frames per video second,
    ``trail`` seconds of path behind each vessel, ``view`` as in :func:`frame_plan`;
    ``polar`` adds the invader-frame panel (:func:`_draw_polar`) on the right, making
    frames (size, 2·size, 3); ``progress(done, total)`` after each frame.
    """
    check_positive("trail", trail)
    check_integer("size", size, MIN_SIZE)  # pixels
    idx, views = frame_plan(result, fps=fps, speed=speed, view=view)
    sc = result.scenario
    poses = np.concatenate([result.hunters[..., :3], result.invader[:, None, :3]], axis=1)
    _, canvas, axes = _figure(size, sc.n_hunters, polar=polar)
    ax, pax = axes if polar else (axes, None)
    rmax = polar_limits(result, idx, smooth=max(1, round(fps))) if polar else None
    for done, (k, limits) in enumerate(zip(idx, views, strict=True), start=1):
        ax.clear()
        first = np.searchsorted(result.time, result.time[k] - trail)
        t = float(result.time[k])
        _draw(ax, sc, t, poses[k], poses[first : k + 1], limits)
        if polar:
            pax.clear()
            _draw_polar(pax, sc, t, poses[k], poses[first : k + 1], float(rmax[done - 1]))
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
    view: str = "follow",
    polar: bool = False,
    progress: Progress | None = None,
) -> Path:
    """Write ``result`` as an animation to ``out`` (``.gif`` or ``.mp4``) atomically.

    An ``.mp4`` needs ffmpeg on the PATH; without it the animation is written as a GIF
    beside it (same name, ``.gif``). Returns the path written. Options as in
    :func:`render_frames`; a GIF takes at most :data:`GIF_MAX_FPS`. All options are
    checked (:func:`check_animation_options`) before the first frame is drawn.
    """
    out = check_animation_options(
        out, fps=fps, speed=speed, trail=trail, size=size, view=view,
        t_final=float(result.time[-1]), polar=polar,
    )  # fmt: skip
    opts = {"fps": fps, "speed": speed, "trail": trail, "size": size, "view": view,
            "polar": polar}  # fmt: skip
    frames = render_frames(result, **opts, progress=progress)
    if out.suffix.lower() == ".mp4":
        _write_mp4(frames, out, fps=fps, size=size, width=2 * size if polar else size)
    else:
        _write_gif(frames, out, fps=fps)
    return out


def check_animation_options(
    out: str | Path,
    *,
    fps: float = 15.0,
    speed: float = 10.0,
    trail: float = 30.0,
    size: int = 480,
    view: str = "follow",
    t_final: float | None = None,
    polar: bool = False,
) -> Path:
    """Check the options of :func:`animate` before anything is simulated or drawn.

    With ``t_final`` [s], the length of the run, the animation's size is checked too
    (:func:`check_animation_size`). Returns the path that will be written (``.mp4``
    becomes ``.gif`` without ffmpeg); raises :class:`ConfigError` naming the first bad
    option.
    """
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise ConfigError(f"out: animation file must end in .gif or .mp4, got {str(out)!r}")
    if suffix == ".mp4" and not ffmpeg_available():
        out, suffix = out.with_suffix(".gif"), ".gif"
    check_positive("fps", fps)
    check_positive("speed", speed)
    check_positive("trail", trail)
    check_integer("size", size, MIN_SIZE)  # pixels
    if view not in ("follow", "fixed"):
        raise ConfigError(f"view must be 'follow' or 'fixed', got {view!r}")
    if suffix == ".mp4" and size % 2:
        raise ConfigError(f"size must be even for MP4 (H.264), got {size!r}")
    if suffix == ".gif":
        _check_gif_fps(fps)
    if t_final is not None:
        n_frames = frame_count(t_final, fps=fps, speed=speed)
        check_animation_size(n_frames, size=size, suffix=suffix, width=2 * size if polar else None)
    return out


def check_animation_size(
    n_frames: int, *, size: int, suffix: str, width: int | None = None
) -> None:
    """Refuse, before anything is drawn, an animation that cannot fit in memory or time.

    ``n_frames`` frames (:func:`frame_times`) of ``width`` (default ``size``) x ``size``
    pixels: a GIF holds
    every frame quantised (one byte per pixel) until it is written, which may take at most
    :data:`~usvhunt.simulation.RECORD_MEMORY_FRACTION` of the available memory, as a run's
    records; any animation may take at most :data:`~usvhunt.simulation.MAX_RUN_SECONDS`
    to draw at :data:`FRAMES_PER_SECOND`. Raises :class:`ConfigError` with the estimate.
    """
    from ..simulation import (
        MAX_RUN_SECONDS,
        RECORD_MEMORY_FRACTION,
        SMALL_RECORD_BYTES,
        available_memory,
        format_duration,
    )  # fmt: skip

    problems = []
    width = size if width is None else width
    need = n_frames * width * size if suffix == ".gif" else 0
    if need > SMALL_RECORD_BYTES:
        available = available_memory()
        if need > RECORD_MEMORY_FRACTION * available:
            problems.append(
                f"a GIF holds its {n_frames} frames of {width}x{size} px in memory before it "
                f"is written: {need / 2**30:.3g} GiB, more than {RECORD_MEMORY_FRACTION:g} of "
                f"the {available / 2**30:.3g} GiB available"
            )
    seconds = n_frames / FRAMES_PER_SECOND
    if seconds > MAX_RUN_SECONDS:
        problems.append(
            f"drawing {n_frames} frames would take about {format_duration(seconds)} at "
            f"{FRAMES_PER_SECOND:g} frames/s, more than the {MAX_RUN_SECONDS / 3600:g} h "
            "a run may take"
        )
    if problems:
        raise ConfigError(
            "animation too large: " + "; ".join(problems) + "; raise speed (simulated "
            "seconds per video second) or lower fps"
            + (" or size, or write an .mp4 (streamed to ffmpeg)" if need else "")
        )


def _save_gif(frames, target, *, fps: float) -> None:
    """Quantise RGB ``frames`` to 128 colours and save them as a looping GIF to ``target``."""
    from PIL import Image

    images = [Image.fromarray(f).quantize(colors=128, dither=Image.Dither.NONE) for f in frames]
    images[0].save(
        target, format="GIF", save_all=True, append_images=images[1:],
        duration=gif_durations(len(images), fps), loop=0,
    )  # fmt: skip


def _write_gif(frames, out: Path, *, fps: float) -> None:
    with atomic_path(out) as tmp:
        _save_gif(frames, tmp, fps=fps)


def _write_mp4(frames, out: Path, *, fps: float, size: int, width: int | None = None) -> None:
    with atomic_path(out) as tmp:
        cmd = [
            "ffmpeg", "-y", "-loglevel", "error", "-f", "rawvideo", "-pix_fmt", "rgb24",
            "-s", f"{size if width is None else width}x{size}", "-r", f"{fps:g}", "-i", "-",
            "-an", "-vcodec", "libx264",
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

    fps = options.get("fps", 15.0)
    _check_gif_fps(fps)
    n_frames = frame_count(float(result.time[-1]), fps=fps, speed=options.get("speed", 10.0))
    size = options.get("size", 480)
    width = 2 * size if options.get("polar", False) else None
    check_animation_size(n_frames, size=size, suffix=".gif", width=width)
    buf = io.BytesIO()
    _save_gif(render_frames(result, **options), buf, fps=fps)
    return buf.getvalue()

"""Rendering shared by both environments: ``"rgb_array"`` frames and a ``"human"`` window."""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import ConfigError
from .core import EpisodeError

#: Render modes both environments support.
RENDER_MODES = ("human", "rgb_array")


def check_render_mode(render_mode: str | None) -> str | None:
    """Raise :class:`ConfigError` unless ``render_mode`` is None or one of RENDER_MODES."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ConfigError(f"render_mode must be None, 'human' or 'rgb_array', got {render_mode!r}")
    return render_mode


def interactive_backend() -> str | None:
    """The backend pyplot uses, if it can open windows; None in a headless process.

    Resolves pyplot's backend (on a desktop this picks a GUI toolkit, headless it picks
    Agg) — only ``render_mode="human"`` calls this, because only it wants a window.
    """
    import matplotlib
    from matplotlib.backends import BackendFilter, backend_registry

    backend = matplotlib.get_backend().lower()
    files_only = {b.lower() for b in backend_registry.list_builtin(BackendFilter.NON_INTERACTIVE)}
    if backend in files_only or "inline" in backend:
        return None
    return backend


class HumanWindow:
    """A matplotlib window showing the latest frame.

    Without an interactive matplotlib backend (a headless process, ``MPLBACKEND=Agg``, a
    GUI toolkit that fails to start) it warns once (:class:`UserWarning`) and shows
    nothing; the environment keeps stepping as with ``render_mode=None``.
    """

    def __init__(self, fps: float):
        self.fps = fps
        self._fig = None
        self._image = None
        self.disabled = False  # set after the warning: no window in this process

    def _degrade(self, why: str) -> None:
        self.disabled = True
        warnings.warn(
            f"render_mode='human' shows nothing: {why}. Set an interactive backend "
            "(e.g. MPLBACKEND=TkAgg or QtAgg, with a display) to watch, or use "
            "render_mode='rgb_array' for frames",
            UserWarning,
            stacklevel=5,
        )

    def show(self, frame: np.ndarray) -> None:
        """Display ``frame`` (H, W, 3) uint8 and let the GUI event loop run for 1/fps s."""
        if self.disabled:
            return
        import matplotlib.pyplot as plt

        try:
            backend = interactive_backend()
            if backend is None:
                import matplotlib

                self._degrade(
                    f"matplotlib's backend {matplotlib.get_backend()!r} cannot open a window"
                )
                return
            if self._fig is None or not plt.fignum_exists(self._fig.number):
                self._fig, ax = plt.subplots()
                ax.set_axis_off()
                self._image = ax.imshow(frame)
                plt.show(block=False)
            else:
                self._image.set_data(frame)
            self._fig.canvas.draw_idle()
            plt.pause(1.0 / self.fps)
        except Exception as exc:  # the GUI toolkit failed (no display, missing Tk ...)
            self.close()
            self._degrade(f"the window could not be opened ({type(exc).__name__}: {exc})")

    def close(self) -> None:
        """Close the window if one is open."""
        if self._fig is not None:
            import matplotlib.pyplot as plt

            plt.close(self._fig)
            self._fig = None


class RenderMixin:
    """Core, render mode, ``render`` and ``close``, shared by both environments."""

    def _setup(self, core, render_mode: str | None) -> None:
        """Attach the :class:`~usvhunt.envs.core.HuntingCore` and the render settings."""
        self.core = core
        self.render_mode = check_render_mode(render_mode)
        self.metadata = {**self.metadata, "render_fps": 1.0 / core.dt_env}
        self._window = HumanWindow(1.0 / core.dt_env) if render_mode == "human" else None

    def render(self) -> np.ndarray | None:
        """The scene as an RGB array (``"rgb_array"``), shown in a window (``"human"``)."""
        if self.render_mode is None:
            return None
        if self.core.stepper is None:
            raise EpisodeError("render: call reset() before render()")
        if self.render_mode == "human" and self._window.disabled:
            return None  # no window in this process (warned once): skip drawing the frame
        frame = self.core.render_rgb()
        if self.render_mode == "human":
            self._window.show(frame)
            return None
        return frame

    def close(self) -> None:
        """Close the render window, if any."""
        if self._window is not None:
            self._window.close()

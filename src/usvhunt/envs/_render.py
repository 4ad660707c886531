"""Rendering shared by both environments: ``"rgb_array"`` frames and a ``"human"`` window."""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError, UsvhuntError

#: Render modes both environments support.
RENDER_MODES = ("human", "rgb_array")


def check_render_mode(render_mode: str | None) -> str | None:
    """Raise :class:`ConfigError` unless ``render_mode`` is None or one of RENDER_MODES."""
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ConfigError(f"render_mode must be None, 'human' or 'rgb_array', got {render_mode!r}")
    return render_mode


class HumanWindow:
    """A matplotlib window showing the latest frame (needs an interactive backend).

    ``import usvhunt.plots`` selects the non-interactive Agg backend; to watch an env,
    choose an interactive one afterwards, e.g. ``matplotlib.use("TkAgg")``.
    """

    def __init__(self, fps: float):
        self.fps = fps
        self._fig = None
        self._image = None

    def show(self, frame: np.ndarray) -> None:
        """Display ``frame`` (H, W, 3) uint8 and let the GUI event loop run for 1/fps s."""
        import matplotlib
        import matplotlib.pyplot as plt

        backend = matplotlib.get_backend().lower()
        if backend in ("agg", "pdf", "ps", "svg", "cairo", "template") or "inline" in backend:
            raise UsvhuntError(
                f"render_mode='human' needs an interactive matplotlib backend, the current "
                f"one is {backend!r}; call matplotlib.use('TkAgg') (or QtAgg) first, or use "
                f"render_mode='rgb_array'"
            )
        if self._fig is None or not plt.fignum_exists(self._fig.number):
            self._fig, ax = plt.subplots()
            ax.set_axis_off()
            self._image = ax.imshow(frame)
            plt.show(block=False)
        else:
            self._image.set_data(frame)
        self._fig.canvas.draw_idle()
        plt.pause(1.0 / self.fps)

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
        frame = self.core.render_rgb()
        if self.render_mode == "human":
            self._window.show(frame)
            return None
        return frame

    def close(self) -> None:
        """Close the render window, if any."""
        if self._window is not None:
            self._window.close()

"""Top-view drawing of the slewing beam (inertial frame) for the environments' render modes.

Geometry (docs/model.md, frames and kinematics): a point of the beam axis at abscissa x in [0, L] from the clamped
root, displaced by (u, v) in the beam frame, sits in the hub frame at

    P_R = R + T_R(alpha) (x + u, v),   R = (R0, 0),

and in the inertial frame at P_G = T_G(psi) P_R. The root is on the hub rim, and the beam axis is
turned by the clamping angle alpha (counter-clockwise > 0) from the hub radius through the root.
Displacements are drawn magnified (MAGNIFY; 1 % of L shows as 10 % of L).

A trace entry is a dict: t [s], psi [rad], target [rad], q (n,) free dofs, T0 [s], and optionally
alpha [rad] (the episode's clamping angle; default: the configured mean).
"""

from __future__ import annotations

import shutil
import warnings
from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.animation import FFMpegWriter, PillowWriter
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Circle
from PIL import Image

from rotbeam_env.atomic import atomic_path
from rotbeam_env.envs.config import EnvConfig
from rotbeam_env.fem import assembly
from rotbeam_env.fem.model import BeamModel

#: Magnification of the displacements u, v in the drawing.
MAGNIFY = 10.0
SIZE_PX = 480
DPI = 100
BEAM_COLOR = "#d62728"
TRACE_COLOR = "#1f77b4"
TARGET_COLOR = "#2ca02c"
HUB_COLOR = "#7f7f7f"

_NON_INTERACTIVE = {"agg", "cairo", "pdf", "pgf", "ps", "svg", "template"}


def _rot(a):
    """Rotation matrices (..., 2, 2) of angles a."""
    c, s = np.cos(a), np.sin(a)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


class _GifWriter(PillowWriter):
    """matplotlib's PillowWriter fed with the renderer's blitted frames, quantised to one shared palette.

    (PillowWriter.grab_frame redraws the whole figure, and Pillow then median-cut quantises every
    frame: some 60 ms a frame; this takes a few.)
    """

    _palette = None

    def set_palette(self, frames: Sequence[np.ndarray]) -> None:
        self._palette = Image.fromarray(np.concatenate(frames, 0)).quantize(colors=256, dither=Image.Dither.NONE)

    def add(self, rgb: np.ndarray) -> None:
        self._frames.append(Image.fromarray(rgb).quantize(palette=self._palette, dither=Image.Dither.NONE))


def _ffmpeg() -> str | None:
    """The ffmpeg program for .mp4: the one on PATH, else the build the imageio-ffmpeg package
    ships (the `video` extra); None when there is neither."""
    exe = shutil.which("ffmpeg")
    if exe is not None:
        return exe
    try:
        import imageio_ffmpeg
    except ImportError:
        return None
    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError:  # (the package without a binary for this platform)
        return None


class Renderer:
    """Draws trace states into a reused matplotlib Agg figure; `frame` gives an (H, W, 3) uint8 RGB array."""

    def __init__(self, config: EnvConfig, model: BeamModel):
        self.config = config
        self.model = model
        self.R0 = float(model.hub_radius)
        self.L = float(model.length)
        self.alpha0 = float(config.plant.beam.clamp_angle)
        self.X = np.linspace(0.0, self.L, model.n_elem + 1)
        self._n_full = assembly.DOFS_PER_NODE * (model.n_elem + 1)
        self._free = np.asarray(model.free)
        self._window = None  # (figure, image) of human mode
        self._warned = False

        self.fig = Figure(figsize=(SIZE_PX / DPI, SIZE_PX / DPI), dpi=DPI)
        self.canvas = FigureCanvasAgg(self.fig)
        ax = self.ax = self.fig.add_axes((0.02, 0.02, 0.96, 0.96))
        lim = 1.12 * (self.R0 + self.L)
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
        ax.add_patch(Circle((0.0, 0.0), self.L + self.R0, fill=False, ls=":", lw=0.6, color="0.85"))
        self.hub = ax.add_patch(Circle((0.0, 0.0), max(self.R0, 1e-3 * self.L), fc="0.88", ec=HUB_COLOR, lw=1.0))
        (self.hub_mark,) = ax.plot([], [], color="k", lw=1.5, solid_capstyle="butt")
        (self.target,) = ax.plot([], [], color=TARGET_COLOR, lw=1.2, ls="--")
        (self.axis,) = ax.plot([], [], color="0.6", lw=1.0, alpha=0.6)
        (self.tip_trace,) = ax.plot([], [], color=TRACE_COLOR, lw=0.8)
        (self.beam,) = ax.plot([], [], color=BEAM_COLOR, lw=2.5, solid_capstyle="round")
        (self.tip,) = ax.plot([], [], "o", color=BEAM_COLOR, ms=4)
        self.text = ax.text(
            0.02, 0.98, "", transform=ax.transAxes, va="top", ha="left", fontsize=9, family="DejaVu Sans"
        )
        ax.text(
            0.02,
            0.02,
            f"deflection x {MAGNIFY:g}",
            transform=ax.transAxes,
            va="bottom",
            ha="left",
            fontsize=8,
            color="0.3",
        )
        ax.text(
            0.98, 0.02, "- - target ψ*", transform=ax.transAxes, va="bottom", ha="right", fontsize=8, color=TARGET_COLOR
        )
        # Blitting: the static part is drawn once, the moving artists over it in a fixed order.
        self._dynamic = (self.target, self.axis, self.tip_trace, self.hub_mark, self.beam, self.tip, self.text)
        for a in self._dynamic:
            a.set_animated(True)
        self._background = None

    # -- geometry ---------------------------------------------------------------------------------
    def nodal(self, q) -> tuple[np.ndarray, np.ndarray]:
        """Nodal u, v (..., n_elem + 1) [m] from free dofs q (..., n); constrained dofs are 0."""
        q = np.asarray(q, float)
        if q.shape[-1] != self._free.size:
            raise ValueError(f"trace q has {q.shape[-1]} dofs, the model {self._free.size}")
        full = np.zeros(q.shape[:-1] + (self._n_full,))
        full[..., self._free] = q
        d = assembly.DOFS_PER_NODE
        return full[..., assembly.U :: d], full[..., assembly.V :: d]

    def positions(self, psi, q, alpha=None, magnify: float = MAGNIFY) -> np.ndarray:
        """Inertial (x, y) (..., n_elem + 1, 2) of the nodes for hub angles psi (...) and dofs q (..., n)."""
        u, v = self.nodal(q)
        alpha = self.alpha0 if alpha is None else alpha
        local = np.stack([self.X + magnify * u, magnify * v], -1)  # beam frame, (..., N, 2)
        hub = np.array([self.R0, 0.0]) + np.einsum("...ij,...nj->...ni", _rot(np.asarray(alpha, float)), local)
        return np.einsum("...ij,...nj->...ni", _rot(np.asarray(psi, float)), hub)

    def _rigid(self, psi, alpha) -> np.ndarray:
        """(2, 2): root and tip of the undeformed axis at hub angle psi."""
        return self.positions(psi, np.zeros(self._free.size), alpha)[[0, -1]]

    # -- drawing ----------------------------------------------------------------------------------
    def _draw(self, trace: Sequence[dict]) -> None:
        if trace:
            s = trace[-1]
            alpha = float(s.get("alpha", self.alpha0))
            psi, target, t, q = float(s["psi"]), float(s["target"]), float(s["t"]), s["q"]
        else:
            alpha, psi, target, t, q = self.alpha0, 0.0, 0.0, 0.0, np.zeros(self._free.size)
        p = self.positions(psi, q, alpha)
        self.beam.set_data(p[:, 0], p[:, 1])
        self.tip.set_data(p[-1:, 0], p[-1:, 1])
        a = self._rigid(psi, alpha)
        self.axis.set_data(a[:, 0], a[:, 1])
        g = self._rigid(target, alpha)
        self.target.set_data(np.r_[0.0, g[:, 0]], np.r_[0.0, g[:, 1]])
        self.hub_mark.set_data([0.0, a[0, 0]], [0.0, a[0, 1]])
        if len(trace) > 1:
            psis = np.array([float(e["psi"]) for e in trace])
            alphas = np.array([float(e.get("alpha", self.alpha0)) for e in trace])
            qs = np.stack([np.asarray(e["q"], float) for e in trace])
            tips = self.positions(psis, qs, alphas)[:, -1]
            self.tip_trace.set_data(tips[:, 0], tips[:, 1])
        else:
            self.tip_trace.set_data([], [])
        self.text.set_text(f"t = {t:6.2f} s\nψ  = {psi:+.4f} rad\nψ* = {target:+.4f} rad\nα  = {alpha:+.3f} rad")

    def frame(self, trace: Sequence[dict]) -> np.ndarray:
        """RGB image (H, W, 3) uint8 of the last state of `trace`, with the tip path of all its states."""
        self._draw(trace)
        return self._render()

    def _render(self) -> np.ndarray:
        if self._background is None:
            self.canvas.draw()  # animated artists are left out
            self._background = self.canvas.copy_from_bbox(self.fig.bbox)
        self.canvas.restore_region(self._background)
        for a in self._dynamic:
            self.ax.draw_artist(a)
        return np.array(np.asarray(self.canvas.buffer_rgba())[..., :3])  # a copy: the buffer is reused

    # -- human mode -------------------------------------------------------------------------------
    def show(self, frame: np.ndarray) -> None:
        """Show `frame` in a matplotlib window updated in place (non-blocking); no-op on a non-GUI backend."""
        import matplotlib
        import matplotlib.pyplot as plt

        backend = matplotlib.get_backend().lower()
        if backend in _NON_INTERACTIVE or "inline" in backend:
            if not self._warned:
                warnings.warn(
                    f"render_mode='human': matplotlib backend {backend!r} cannot open a window; "
                    "nothing is shown (use render_mode='rgb_array' or an interactive backend)",
                    RuntimeWarning,
                    stacklevel=2,
                )
                self._warned = True
            return
        if self._window is None or not plt.fignum_exists(self._window[0].number):
            fig = plt.figure("rotbeam_env", figsize=(SIZE_PX / DPI, SIZE_PX / DPI), dpi=DPI)
            ax = fig.add_axes((0, 0, 1, 1))
            ax.set_axis_off()
            self._window = (fig, ax.imshow(frame))
            plt.show(block=False)
        fig, im = self._window
        im.set_data(frame)
        fig.canvas.draw_idle()
        fig.canvas.flush_events()

    # -- animation --------------------------------------------------------------------------------
    def save(self, trace: Sequence[dict], path: str | Path, fps: float) -> Path:
        """Write every state of `trace` as one frame of an animation (.gif, or .mp4 with ffmpeg), atomically."""
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in (".gif", ".mp4"):
            raise ValueError(f"animation path {str(path)!r}: unknown suffix {path.suffix!r}; use .gif or .mp4")
        exe = _ffmpeg() if suffix == ".mp4" else None
        if suffix == ".mp4" and exe is None:
            raise RuntimeError(
                f"cannot write {path}: .mp4 needs ffmpeg, and there is none on PATH nor from the "
                "imageio-ffmpeg package; pip install 'rotbeam_env[video]', install ffmpeg, or save a .gif"
            )
        if not trace:
            raise ValueError("save(): the trace is empty (reset the environment first)")
        with atomic_path(path, suffix=suffix) as tmp:
            if suffix == ".gif":
                writer = _GifWriter(fps=fps)
                with writer.saving(self.fig, tmp, dpi=DPI):
                    ends = sorted({1, (len(trace) + 1) // 2, len(trace)})
                    writer.set_palette([self.frame(trace[:k]) for k in ends])
                    for i in range(len(trace)):
                        writer.add(self.frame(trace[: i + 1]))
            else:
                for a in self._dynamic:  # full redraws through the public grab_frame
                    a.set_animated(False)
                try:
                    with matplotlib.rc_context({"animation.ffmpeg_path": exe}):
                        writer = FFMpegWriter(fps=fps)
                        with writer.saving(self.fig, tmp, dpi=DPI):
                            for i in range(len(trace)):
                                self._draw(trace[: i + 1])
                                writer.grab_frame()
                finally:
                    for a in self._dynamic:
                        a.set_animated(True)
        return path

    def close(self) -> None:
        """Close the human-mode window, if any."""
        if self._window is not None:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
            self._window = None

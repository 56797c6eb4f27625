"""A matplotlib backend with windows that are not on a screen (Agg canvases with a window manager
that records `show` and `flush_events`), so that render_mode='human' runs its window path in a
headless test: `matplotlib.pyplot.switch_backend("module://window_backend")`."""

from __future__ import annotations

from matplotlib.backend_bases import FigureManagerBase, _Backend
from matplotlib.backends.backend_agg import FigureCanvasAgg

events: list[str] = []  # what the windows were asked to do, in order


class FigureManager(FigureManagerBase):
    def show(self):
        events.append("show")


class FigureCanvas(FigureCanvasAgg):
    manager_class = FigureManager

    def flush_events(self):
        events.append("flush")


@_Backend.export
class _BackendWindow(_Backend):
    FigureCanvas = FigureCanvas
    FigureManager = FigureManager

    @staticmethod
    def mainloop():
        pass

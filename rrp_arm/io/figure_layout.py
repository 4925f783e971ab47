"""Where a figure's axes go: fixed margins, checked once drawn, solved when they do not fit.

Matplotlib's constrained layout measures every tick label and title before drawing, which is
as slow as drawing the figure once more (40 % of a report's figure time). Our figures' contents
are known, so their axes are placed by margins in inches (:func:`grid`); after the PNG is drawn,
:func:`fits` checks what was drawn (every label inside the figure, none over another or over a
plotting area), and :func:`rrp_arm.io.plots.save` falls back to constrained layout when it
does not fit. No layout can shrink a line wider than the figure: titles, which carry scenario
names and statuses, are broken into lines first (:func:`wrap`).
"""

from __future__ import annotations

import textwrap
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.text import Text

TOLERANCE_PX = 2.0
"""How far [px] a label may stray past the figure's edge or touch another before it counts."""

CHARACTER_EM = 0.62
"""Width of an average character of a title [em] (DejaVu Sans: digits 0.64, letters ~0.55)."""

LINE = 0.2
"""Height of a line of a 12-point title [in], for the top margins."""


def wrap(text: str, fig: Figure, fontsize: float = 12.0) -> tuple[str, int]:
    """A title broken at spaces into lines as wide as the figure, and how many lines.

    Titles hold scenario names and statuses, which may be long: no layout can shrink a line
    wider than the figure, so it is broken before drawing.
    """
    characters = max(int(fig.get_figwidth() * 72.0 / (CHARACTER_EM * fontsize)), 20)
    lines = [line for part in text.split("\n") for line in textwrap.wrap(part, characters) or [""]]
    return "\n".join(lines), len(lines)


def grid(
    fig: Figure,
    nrows: int = 1,
    ncols: int = 1,
    *,
    left: float = 0.9,
    right: float = 0.25,
    top: float = 0.55,
    bottom: float = 0.6,
    wspace: float = 0.9,
    hspace: float = 0.45,
) -> dict[str, float]:
    """``gridspec_kw`` of an ``nrows × ncols`` grid with these margins and gaps [in].

    Example: ``fig.subplots(2, 3, gridspec_kw=grid(fig, 2, 3, bottom=0.9))``.
    """
    width, height = fig.get_size_inches()
    axes_width = (width - left - right - (ncols - 1) * wspace) / ncols
    axes_height = (height - top - bottom - (nrows - 1) * hspace) / nrows
    return {
        "left": left / width,
        "right": 1.0 - right / width,
        "bottom": bottom / height,
        "top": 1.0 - top / height,
        "wspace": wspace / axes_width,
        "hspace": hspace / axes_height,
    }


def _drawn_texts(fig: Figure) -> list[Text]:
    """The texts the last draw showed: titles, axis and tick labels, legends."""
    texts: list[Any] = [getattr(fig, "_suptitle", None)]  # no public getter of the artist
    legends = [*fig.legends, *(ax.get_legend() for ax in fig.axes)]
    for legend in legends:
        if legend is not None:
            texts += legend.get_texts()
    for ax in fig.axes:
        texts.append(ax.title)
        for axis in (ax.xaxis, ax.yaxis):
            texts += [axis.label, axis.offsetText]
            # The ticks inside the view, as the draw chose them: the public getters also
            # return ticks past the view, which are not drawn.
            ticks: Any = axis._update_ticks()  # type: ignore[union-attr]  # noqa: SLF001
            for tick in ticks:
                texts += [tick.label1, tick.label2]
    return [t for t in texts if t is not None and t.get_visible() and t.get_text().strip()]


def fits(fig: Figure) -> bool:
    """Whether the figure as last drawn shows every label whole and apart.

    Every drawn text must lie inside the figure, overlap no other text, and stay off every
    plotting area (axes' titles and labels sit outside them).
    """
    canvas = fig.canvas
    if not isinstance(canvas, FigureCanvasAgg):
        raise TypeError("fits() reads the drawing of an Agg canvas (FigureCanvasAgg(fig))")
    renderer = canvas.get_renderer()
    boxes = np.array([t.get_window_extent(renderer).extents for t in _drawn_texts(fig)])
    if boxes.size == 0:
        return True
    tol = TOLERANCE_PX
    x0, y0, x1, y1 = boxes.T
    width, height = fig.bbox.width, fig.bbox.height
    if x0.min() < -tol or y0.min() < -tol or x1.max() > width + tol or y1.max() > height + tol:
        return False
    apart = (x1[:, None] <= x0[None, :] + tol) | (x1[None, :] <= x0[:, None] + tol)
    apart |= (y1[:, None] <= y0[None, :] + tol) | (y1[None, :] <= y0[:, None] + tol)
    np.fill_diagonal(apart, True)
    if not apart.all():
        return False
    for ax in fig.axes:
        a = ax.bbox.extents
        off = (x1 <= a[0] + tol) | (x0 >= a[2] - tol) | (y1 <= a[1] + tol) | (y0 >= a[3] - tol)
        if not off.all():
            return False
    return True

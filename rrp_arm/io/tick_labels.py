r"""Log-axis tick labels as plain text: ``10⁻⁴`` in Unicode superscripts, not mathtext.

Matplotlib labels log axes ``$\mathdefault{10^{-4}}$``, typeset by mathtext. Its parse cache
belongs to each renderer, and every figure, PNG or SVG, has a renderer of its own: so every
label of every figure was parsed anew, and half of the report's mathtext time went to tick
labels. The same label written with superscript characters is laid out like any other text.
"""

from __future__ import annotations

import re

from matplotlib.figure import Figure
from matplotlib.ticker import Formatter

_SUPERSCRIPTS = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")
_POWER = re.compile(
    r"\$\\mathdefault\{(?P<sign>-?)(?:(?P<coeff>\d+(?:\.\d+)?)\\times)?(?P<base>\d+)\^\{(?P<exp>-?\d+)\}\}\$"
)
_NUMBER = re.compile(r"\$\\mathdefault\{(?P<number>-?\d+(?:\.\d+)?(?:e[-+]?\d+)?)\}\$")
MINUS = "\N{MINUS SIGN}"


def plain_power(label: str) -> str:
    r"""A log-axis label without mathtext, or the label unchanged if it is not a plain power.

    Examples: ``$\mathdefault{10^{-4}}$`` → ``10⁻⁴``; ``$\mathdefault{2\times10^{3}}$`` →
    ``2×10³``; ``$\mathdefault{0.5}$`` → ``0.5``; ``""`` (an unlabelled minor tick) → ``""``.
    """
    power = _POWER.fullmatch(label)
    if power is not None:
        coeff = f"{power['coeff']}×" if power["coeff"] else ""
        exponent = power["exp"].translate(_SUPERSCRIPTS)
        return f"{MINUS if power['sign'] else ''}{coeff}{power['base']}{exponent}"
    number = _NUMBER.fullmatch(label)
    if number is not None:
        return number["number"].replace("-", MINUS)
    return label


class PlainPowers(Formatter):
    """The labels of a log axis's own formatter (which ticks, which values), as plain text."""

    def __init__(self, inner: Formatter) -> None:
        self.inner = inner

    def set_axis(self, axis) -> None:
        """Attach to an axis, and the wrapped formatter with it (it reads the view)."""
        super().set_axis(axis)
        self.inner.set_axis(axis)

    def set_locs(self, locs) -> None:
        """The ticks about to be labelled (the wrapped formatter picks its minor labels)."""
        self.inner.set_locs(locs)

    def __call__(self, x: float, pos: int | None = None) -> str:
        """The wrapped formatter's label of x, as plain text."""
        return plain_power(self.inner(x, pos))

    def format_data(self, value: float) -> str:
        """The wrapped formatter's full-precision text (cursor read-outs)."""
        return self.inner.format_data(value)

    def format_data_short(self, value: float) -> str:
        """The wrapped formatter's short text (cursor read-outs)."""
        return self.inner.format_data_short(value)


def plain_log_labels(fig: Figure) -> None:
    """Give every log axis of the figure plain-text tick labels (once; idempotent)."""
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() != "log":
                continue
            for get, set_ in ((axis.get_major_formatter, axis.set_major_formatter),
                              (axis.get_minor_formatter, axis.set_minor_formatter)):  # fmt: skip
                formatter = get()
                if not isinstance(formatter, PlainPowers):
                    set_(PlainPowers(formatter))

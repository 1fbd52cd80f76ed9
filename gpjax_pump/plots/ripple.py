"""Figures of a ripple point in the style of the thesis's Fig. 162-165: the pressure at the
sensor over one revolution net of its mean, and bars of the first harmonics of the
tooth-passing frequency (with the pump's blocked and anechoic ripple beside them)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import units as u
from ..ripple import time_history
from .geometry import new_figure, save_figure

__all__ = ["ripple_figures", "ripple_history_figure", "ripple_spectrum_figure"]


def ripple_history_figure(res, path, *, teeth: int, speed, title: str = "") -> Path:
    """Pressure ripple at the sensor over one revolution, net of its mean (bar)."""
    phi, _, p = time_history(np.asarray(res.pressure), teeth, speed)
    fig = new_figure((8.0, 4.2))
    ax = fig.add_subplot(111)
    ax.plot(np.degrees(phi), p / u.BAR, label="model")
    ax.set_xlabel("shaft angle [deg]")
    ax.set_ylabel("pressure net of its mean [bar]")
    ax.set_xlim(0.0, 360.0)
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    pp = (p.max() - p.min()) / u.BAR
    text = f"pressure ripple over one revolution: {pp:.3g} bar peak to peak"
    ax.set_title(f"{title}\n{text}" if title else text)
    return save_figure(fig, path)


def ripple_spectrum_figure(res, path, *, orders: int = 5, title: str = "") -> Path:
    """Amplitudes of the first harmonics f_i = i z n / 60 (bar)."""
    k = min(orders, int(np.asarray(res.pressure).shape[-1]))
    f = np.asarray(res.frequency)[:k]
    x = np.arange(k)
    fig = new_figure((8.0, 4.2))
    ax = fig.add_subplot(111)
    w = 0.27
    series = (
        ("at the sensor", res.pressure),
        ("blocked (ISO 10767-1)", res.blocked),
        ("anechoic (ISO 10767-1)", res.anechoic),
    )
    for j, (label, v) in enumerate(series):
        ax.bar(x + (j - 1) * w, np.abs(np.asarray(v)[:k]) / u.BAR, w, label=label)
    ax.set_xticks(x, [f"f{i + 1}\n{fi:.0f} Hz" for i, fi in enumerate(f)])
    ax.set_ylabel("amplitude [bar]")
    ax.grid(alpha=0.3, axis="y")
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or "pressure ripple: first harmonics of the tooth-passing frequency")
    return save_figure(fig, path)


def ripple_figures(res, folder, *, teeth: int, speed, title: str = "") -> list[str]:
    """Both figures into ``folder``; returns their paths."""
    folder = Path(folder)
    return [
        str(ripple_history_figure(res, folder / "ripple_history.png", teeth=teeth,
                                  speed=speed, title=title)),
        str(ripple_spectrum_figure(res, folder / "ripple_harmonics.png", title=title)),
    ]  # fmt: skip

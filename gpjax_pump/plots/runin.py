"""Figures of a run-in: the housing radius against theta before and after, for both gears, as
the thesis's Fig. 97 draws them (theta from the start of the housing profile on the suction
side, Fig. 95)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import units as u
from .geometry import new_figure, save_figure

__all__ = ["bore_profile_figure"]


def bore_profile_figure(
    theta, before, after, path, *, title: str = "", measured: dict | None = None
) -> Path:
    """Draw the bore radius (mm) against theta (deg) before and after, driving gear (a) and
    driven gear (b), into ``path``.

    ``theta`` (K,) in rad; ``before`` and ``after`` (2, K) in m; ``measured``: optional
    ``{label: (theta (rad), radius (2, K'))}`` curves to draw beside them (CMM paths).
    Returns the path written."""
    fig = new_figure((10.0, 4.2))
    axes = fig.subplots(1, 2, sharey=True)
    t = np.degrees(np.asarray(theta))
    before, after = np.asarray(before) / u.MM, np.asarray(after) / u.MM
    for g, (ax, name) in enumerate(zip(axes, ("a) driving gear", "b) driven gear"), strict=True)):
        ax.plot(t, before[g], color="0.5", lw=1.2, ls="--", label="before run-in")
        ax.plot(t, after[g], color="tab:red", lw=1.6, label="after run-in (model)")
        for label, (mt, mr) in (measured or {}).items():
            ax.plot(np.degrees(np.asarray(mt)), np.asarray(mr)[g] / u.MM, lw=0.9, label=label)
        ax.set_title(name, fontsize=10)
        ax.set_xlabel("theta [deg] (0: housing start, suction side)")
        ax.grid(True, lw=0.3)
    axes[0].set_ylabel("housing radius [mm]")
    axes[1].legend(fontsize=8, loc="upper right")
    if title:
        fig.suptitle(title, fontsize=10)
    return save_figure(fig, path)

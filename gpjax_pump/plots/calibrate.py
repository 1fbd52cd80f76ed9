"""Figures of a calibration: model against bench, flow and torque over delivery pressure.

In the style of the thesis's flow and torque figures, one panel per oil temperature. Each speed
has its own colour and marker, chosen to read on white: filled markers are the bench points
with their 1-sigma error bars, the solid line in the speed's colour is the calibrated model,
and the grey dashed line with open markers is the model at the initial values, so that the two
models cannot be confused; the legend says which is which. Input: the ``points`` list of a
:class:`~gpjax_pump.calibration.CalibrationResult` (engineering units already).
"""

from __future__ import annotations

from pathlib import Path

from .geometry import new_figure, save_figure

__all__ = ["INITIAL_COLOUR", "SPEED_COLOURS", "calibration_figures", "quantity_figure"]

_QUANTITIES = {
    "flow": ("flow_lpm", "flow_std_lpm", "model_flow_lpm_before", "model_flow_lpm_after",
             "delivered flow [L/min]"),
    "torque": ("torque_Nm", "torque_std_Nm", "model_torque_Nm_before", "model_torque_Nm_after",
               "shaft torque [N m]"),
}  # fmt: skip

SPEED_COLOURS = (
    "#1f77b4",  # blue
    "#d62728",  # red
    "#2ca02c",  # green
    "#9467bd",  # purple
    "#ff7f0e",  # orange
    "#8c564b",  # brown
    "#e377c2",  # pink
    "#17becf",  # cyan
)
"""One colour per speed, in order: matplotlib's tab10 without its grey (the initial model's)
and its olive, every one dark enough on white. More speeds than colours repeat them, with
another marker (:data:`_MARKERS` has one entry fewer, so the pairs stay distinct)."""

_MARKERS = ("o", "s", "^", "D", "v", "P", "X")

INITIAL_COLOUR = "0.45"
"""The model at the initial values: grey, dashed, open markers."""


def _style(j: int) -> tuple[str, str]:
    return SPEED_COLOURS[j % len(SPEED_COLOURS)], _MARKERS[j % len(_MARKERS)]


def quantity_figure(points, quantity: str, path, *, title: str = "") -> Path:
    """Bench vs model of ``quantity`` ("flow" or "torque") against delivery pressure."""
    from matplotlib.lines import Line2D

    meas, std, before, after, label = _QUANTITIES[quantity]
    temps = sorted({p["T_oil_degC"] for p in points})
    speeds = sorted({p["speed_rpm"] for p in points})
    fig = new_figure((5.2 * len(temps) + 2.6, 4.6))
    axes = [fig.add_subplot(1, len(temps), i + 1) for i in range(len(temps))]
    any_unused = False
    for ax, temp in zip(axes, temps, strict=True):
        for j, n in enumerate(speeds):
            pts = sorted(
                (p for p in points if p["speed_rpm"] == n and p["T_oil_degC"] == temp),
                key=lambda p: p["p_delivery_bar"],
            )
            if not pts:
                continue
            c, m = _style(j)
            x = [p["p_delivery_bar"] for p in pts]
            ax.plot(
                x,
                [p[before] for p in pts],
                ls="--",
                lw=1.0,
                color=INITIAL_COLOUR,
                marker=m,
                ms=4,
                mfc="none",
                mec=INITIAL_COLOUR,
                zorder=2,
            )
            ax.plot(x, [p[after] for p in pts], "-", color=c, lw=1.6, zorder=3)
            used = [p for p in pts if p["used"]]
            ax.errorbar(
                [p["p_delivery_bar"] for p in used],
                [p[meas] for p in used],
                yerr=[p[std] for p in used],
                fmt=m,
                ms=5,
                color=c,
                capsize=2,
                ls="none",
                zorder=4,
            )
            unused = [p for p in pts if not p["used"]]
            if unused:
                any_unused = True
                ax.plot(
                    [p["p_delivery_bar"] for p in unused],
                    [p[meas] for p in unused],
                    "x",
                    ms=6,
                    color=c,
                    zorder=4,
                )
        ax.set_xlabel("delivery pressure [bar gauge]")
        ax.set_ylabel(label)
        ax.set_title(f"T_oil = {temp:g} degC")
        ax.grid(alpha=0.3)
    # One legend for all panels: a speed's entry shows its colour and marker.
    handles = [
        Line2D([], [], color=_style(j)[0], marker=_style(j)[1], ms=5, lw=1.6, label=f"{n:g} rpm")
        for j, n in enumerate(speeds)
    ]
    handles += [
        Line2D([], [], color="k", marker="o", ms=5, ls="none", label="bench, 1 sigma bars"),
        Line2D([], [], color="k", lw=1.6, label="model, calibrated (solid, speed colour)"),
        Line2D([], [], color=INITIAL_COLOUR, ls="--", lw=1.0, marker="o", ms=4, mfc="none",
               label="model, initial values (grey dashed)"),
    ]  # fmt: skip
    if any_unused:
        handles.append(
            Line2D([], [], color="k", marker="x", ls="none", label="not used (did not converge)")
        )
    # Beside the panels, not on them: a map of many speeds leaves no free corner.
    fig.legend(handles=handles, loc="outside right upper", fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    return save_figure(fig, path)


def calibration_figures(points, folder, *, title: str = "") -> list[Path]:
    """``calibration-flow.png`` (and ``calibration-torque.png`` when the points carry torque)
    into ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    made = []
    for q in ("flow", "torque"):
        if points and _QUANTITIES[q][0] in points[0]:
            made.append(quantity_figure(points, q, folder / f"calibration-{q}.png", title=title))
    return made

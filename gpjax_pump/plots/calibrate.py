"""Figures of a calibration: model against bench, flow and torque over delivery pressure.

In the style of the thesis's flow and torque figures: one colour per speed, markers the bench
points with their 1-sigma error bars, a dashed line the model at the initial values and a solid
line the calibrated model; one panel per oil temperature. Input: the ``points`` list of a
:class:`~gpjax_pump.calibrate.CalibrationResult` (engineering units already).
"""

from __future__ import annotations

from pathlib import Path

from .geometry import new_figure, save_figure

__all__ = ["calibration_figures", "quantity_figure"]

_QUANTITIES = {
    "flow": ("flow_lpm", "flow_std_lpm", "model_flow_lpm_before", "model_flow_lpm_after",
             "delivered flow [L/min]"),
    "torque": ("torque_Nm", "torque_std_Nm", "model_torque_Nm_before", "model_torque_Nm_after",
               "shaft torque [N m]"),
}  # fmt: skip


def quantity_figure(points, quantity: str, path, *, title: str = "") -> Path:
    """Bench vs model of ``quantity`` ("flow" or "torque") against delivery pressure."""
    meas, std, before, after, label = _QUANTITIES[quantity]
    temps = sorted({p["T_oil_degC"] for p in points})
    speeds = sorted({p["speed_rpm"] for p in points})
    fig = new_figure((5.2 * len(temps) + 1.0, 4.6))
    axes = [fig.add_subplot(1, len(temps), i + 1) for i in range(len(temps))]
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    for ax, temp in zip(axes, temps, strict=True):
        for j, n in enumerate(speeds):
            pts = sorted(
                (p for p in points if p["speed_rpm"] == n and p["T_oil_degC"] == temp),
                key=lambda p: p["p_delivery_bar"],
            )
            if not pts:
                continue
            c = cmap(j / max(len(speeds) - 1, 1))
            x = [p["p_delivery_bar"] for p in pts]
            used = [p for p in pts if p["used"]]
            ax.errorbar(
                [p["p_delivery_bar"] for p in used],
                [p[meas] for p in used],
                yerr=[p[std] for p in used],
                fmt="o",
                ms=4,
                color=c,
                capsize=2,
                label=f"{n:g} rpm bench",
            )
            unused = [p for p in pts if not p["used"]]
            if unused:
                ax.plot(
                    [p["p_delivery_bar"] for p in unused],
                    [p[meas] for p in unused],
                    "x",
                    color=c,
                    label="not used (model did not converge)",
                )
            ax.plot(x, [p[before] for p in pts], "--", color=c, lw=1.0, alpha=0.8)
            ax.plot(x, [p[after] for p in pts], "-", color=c, lw=1.4)
        ax.plot([], [], "k--", lw=1.0, label="model, initial")
        ax.plot([], [], "k-", lw=1.4, label="model, calibrated")
        ax.set_xlabel("delivery pressure [bar gauge]")
        ax.set_ylabel(label)
        ax.set_title(f"T_oil = {temp:g} degC")
        ax.grid(alpha=0.3)
    axes[-1].legend(loc="best", fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    return save_figure(fig, path)


def calibration_figures(points, folder, *, title: str = "") -> list[Path]:
    """``flow.png`` (and ``torque.png`` when the points carry torque) into ``folder``."""
    folder = Path(folder)
    made = []
    for q in ("flow", "torque"):
        if points and _QUANTITIES[q][0] in points[0]:
            made.append(quantity_figure(points, q, folder / f"calibration-{q}.png", title=title))
    return made

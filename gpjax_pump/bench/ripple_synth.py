"""Synthetic pressure-ripple records from a ripple solve, as a bench would record them.

:func:`synthetic_record` turns a :class:`gpjax_pump.ripple.RippleResult` into a time history at
the sensor over several revolutions, sampled at a bench's rate: the model's harmonics of the
tooth-passing frequency, plus what a real bench adds and the model has none of, a shaft-order
component (the coupling or a manufacturing error, thesis §9.2: one oscillation a revolution)
and the transducer's Gaussian noise, from a seeded ``numpy.random.default_rng``.
:func:`write_synthetic_ripple` writes it as a ripple CSV with its sidecar
(:func:`gpjax_pump.bench.write_ripple_csv`), marked synthetic, with what was added.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import units as u

__all__ = ["SyntheticRipple", "synthetic_record", "write_synthetic_ripple"]

# [ours] a dynamic transducer's noise of 0.02 bar (one sigma) and a first shaft order of
# 0.1 bar: of the order of the thesis's records (Fig. 162-165), not taken from them.
DEFAULT_NOISE_BAR = 0.02
DEFAULT_SHAFT_BAR = 0.1


@dataclasses.dataclass(frozen=True)
class SyntheticRipple:
    """A synthetic record: ``time`` (s), ``pressure`` (Pa gauge, instantaneous) and what went
    into it (SI)."""

    time: np.ndarray
    pressure: np.ndarray
    mean: float
    noise: float
    shaft_amplitude: float
    shaft_phase: float
    seed: int


def synthetic_record(
    res,
    teeth: int,
    speed: float,
    revolutions: float = 10.0,
    sample_rate_hz: float = 51_200.0,
    noise_bar: float = DEFAULT_NOISE_BAR,
    shaft_bar: float = DEFAULT_SHAFT_BAR,
    seed: int = 0,
) -> SyntheticRipple:
    """The record of ``res`` (one unbatched ripple point) at shaft speed ``speed`` (rad/s)."""
    if not revolutions > 0 or not sample_rate_hz > 0:
        raise ValueError("revolutions and sample_rate_hz must be > 0")
    rng = np.random.default_rng(seed)
    period = 2.0 * np.pi / float(speed)
    t = np.arange(0.0, revolutions * period, 1.0 / sample_rate_hz)
    phi = float(speed) * t
    k = np.arange(1, np.asarray(res.pressure).shape[-1] + 1) * teeth
    p = float(res.mean_pressure) + np.real(np.exp(1j * np.outer(phi, k)) @ np.asarray(res.pressure))
    shaft_phase = float(rng.uniform(-np.pi, np.pi))
    p = p + shaft_bar * u.BAR * np.cos(phi + shaft_phase)
    p = p + rng.normal(0.0, noise_bar * u.BAR, size=t.shape)
    return SyntheticRipple(t, p, float(res.mean_pressure), noise_bar * u.BAR,
                           shaft_bar * u.BAR, shaft_phase, seed)  # fmt: skip


def write_synthetic_ripple(path, rec: SyntheticRipple, operating_point: dict, sensor: dict):
    """Write ``rec`` as a ripple CSV and its sidecar; returns the loaded
    :class:`~gpjax_pump.bench.RippleData`."""
    from .writers import write_ripple_csv

    meta = {
        "synthetic": "true",
        "noise_bar": f"{rec.noise / u.BAR:g}",
        "shaft_order_bar": f"{rec.shaft_amplitude / u.BAR:g}",
        "seed": str(rec.seed),
    }
    return write_ripple_csv(
        path, rec.time, rec.pressure / u.BAR, operating_point, sensor=sensor, metadata=meta
    )

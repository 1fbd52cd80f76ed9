"""Builds shared by several test modules (compiled once per pytest run, the suite's main cost)."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import gpjax_pump.geometry.build as geometry_build
from gpjax_pump.cache import cache_dir, cache_disabled_by_env
from gpjax_pump.geometry.tables import periodic_spline_m, spline_eval
from gpjax_pump.hydraulics import model as hm
from gpjax_pump.hydraulics import topology as tp
from gpjax_pump.pump.model import to_values

# The real builder, kept before any test monkeypatches the module attribute.
_BUILD = geometry_build.build_geometry
_BUILT: dict = {}

# Exported programs (gpjax_pump.exported.cached_call) beside the suite's compilation cache:
# tracing the calibration's solve and its tangent takes most of those tests' time, and a second
# run on the machine loads the programs instead (their key covers the package source). None,
# like the compilation cache, under GPJAX_PUMP_NO_CACHE=1.
PROGRAMS = None if cache_disabled_by_env() else cache_dir().parent / "jax-tests-exported"


def _key(pump):
    return tuple(sorted(to_values(pump).items()))


def built_geometry(pump):
    """build_geometry, memoised on the pump's values for the whole pytest run."""
    key = _key(pump)
    if key not in _BUILT:
        geometry = _BUILD(pump)
        jax.block_until_ready(geometry.tables.values)
        _BUILT[key] = geometry
    return _BUILT[key]


def ideal_hydraulics(hyd: hm.Hydraulics) -> tuple[hm.Hydraulics, np.ndarray]:
    """Every gap closed and ideal relief grooves: each tooth space opens to delivery on the way
    to its minimum volume and to suction after it (a wide groove, ramped over 3 degrees).

    Returns it and the kinematic delivered flow per unit speed from the volumes alone: -sum of
    dV/dphi over the tooth spaces on the delivery side."""
    n = hyd.points
    h = 2.0 * np.pi / n
    y = np.array(hyd.y)
    big = 50e-6  # m^2, far more than any chamber needs
    phi = np.arange(n) * h
    d_side = {}
    for g in (1, 2):
        v = y[:, hm.HCOL[f"volume_{g}"]]
        k_min = int(np.argmin(v))
        # Signed angle from the minimum, in (-pi, pi].
        rel = np.angle(np.exp(1j * (phi - phi[k_min])))
        # C1 ramps that both vanish at the minimum, so that no chamber ever joins the two
        # ports (the splines of a step would ring and open both at once).
        x_d = np.clip(-rel / np.radians(3.0), 0.0, 1.0)
        x_s = np.clip(rel / np.radians(3.0), 0.0, 1.0)
        near = np.abs(rel) < np.radians(60.0)
        y[:, hm.HCOL[f"groove_d_{g}"]] = np.where(near, big * x_d * x_d * (3.0 - 2.0 * x_d), 0.0)
        y[:, hm.HCOL[f"groove_s_{g}"]] = np.where(near, big * x_s * x_s * (3.0 - 2.0 * x_s), 0.0)
        d_side[g] = (rel <= 0.0) & (rel > -np.pi)
    for c in ("tip_fp_1", "tip_fv_1", "tip_fp_2", "tip_fv_2"):
        y[:, hm.HCOL[c]] = 0.0
    y = jnp.asarray(y)
    sl, _, _ = tp.layout(tp.connections(hyd.teeth)[0])
    a, b = sl["flank"]
    ideal = eqx.tree_at(
        lambda t: (
            t.y,
            t.m,
            t.lat_fp,
            t.lat_fv,
            t.drain,
            t.sd,
            t.cq_max,
            t.flank_h_min,
            t.groove_d_limit,
            t.groove_s_limit,
        ),
        hyd,
        (
            y,
            periodic_spline_m(y, h),
            0.0 * hyd.lat_fp,
            0.0 * hyd.lat_fv,
            0.0 * hyd.drain,
            0.0 * hyd.sd,
            hyd.cq_max.at[a:b].set(1e-12),
            jnp.full_like(hyd.flank_h_min, 1e-9),
            jnp.full_like(hyd.groove_d_limit, big),
            jnp.full_like(hyd.groove_s_limit, big),
        ),
    )
    # Kinematic flow on a fine grid over one pitch, from the volume splines.
    z = hyd.teeth
    t = np.linspace(0.0, 2.0 * np.pi / z, 400, endpoint=False)
    q = np.zeros_like(t)
    m = periodic_spline_m(hyd.y, h)
    for g in (1, 2):
        col = hm.HCOL[f"volume_{g}"]
        for i in range(z):
            psi = np.mod(t - i * 2.0 * np.pi / z, 2.0 * np.pi)
            _, der = spline_eval(hyd.y, m, h, jnp.asarray(psi))
            dv = np.asarray(der)[:, col]
            k = np.floor(psi / h).astype(int) % n
            q -= np.where(d_side[g][k], dv, 0.0)
    return ideal, q

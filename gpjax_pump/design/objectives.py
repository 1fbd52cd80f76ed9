"""What a design study minimises: named objectives, each a smooth surrogate beside its true value.

Every objective is a number per operating point (the study takes the mean over its points) that
is to be made small. A maximum over the pitch is not differentiable where the peak moves from
one chamber or instant to another, so the optimiser sees a log-sum-exp instead,

    smax_k(x) = max(x) + log(sum(exp(k (x - max(x))))) / k,

which is smooth, lies above the maximum by at most log(N) / k (N samples) and by much less
where the peak is broad (it is: the pressure in a trapped volume rises over several degrees);
the true maximum is reported beside it. The sharpness k is per objective, in the objective's
own unit (below).

- ``peak_trapped_pressure``: the highest chamber pressure over the pitch as a multiple of the
  delivery pressure (gauge; 1 means no overshoot). k = 200.
- ``cavitation``: how far (bar) the lowest chamber pressure falls below the suction pressure
  minus ``CAVITATION_MARGIN_BAR``; 0 where it does not. The smooth minimum takes k = 50 per
  bar and the ramp a C1 corner over 0.05 bar.
- ``flow_ripple``: peak to peak of the delivered flow over a revolution over its mean
  (a fraction). k = 1000.
- ``volumetric_efficiency``, ``hydromechanical_efficiency``, ``overall_efficiency``: the loss
  fraction 1 - eta (so that smaller is better), against the Eq. 102 displacement.
- ``root_stress``: the ISO 6336-3 tooth-root stress factor Y_Fa Y_Sa for the load at the tip
  (:mod:`gpjax_pump.geometry.strength`); the same at every point.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .. import units as u
from ..geometry import smooth
from ..geometry.strength import root_strength

CAVITATION_MARGIN_BAR = 0.2
"""A chamber counts as cavitating once it falls this far below the suction pressure."""

SHARPNESS = {"peak_trapped_pressure": 200.0, "cavitation": 50.0, "flow_ripple": 1000.0}

OBJECTIVES = {
    "peak_trapped_pressure": "highest chamber pressure over delivery pressure (gauge), -",
    "cavitation": "depth of the lowest chamber pressure below suction - "
    f"{CAVITATION_MARGIN_BAR} bar, bar",
    "flow_ripple": "peak-to-peak delivered flow over its mean, -",
    "volumetric_efficiency": "1 - eta_vol (Eq. 102 displacement), -",
    "hydromechanical_efficiency": "1 - eta_hm, -",
    "overall_efficiency": "1 - eta_total, -",
    "root_stress": "ISO 6336-3 root stress factor Y_Fa Y_Sa, load at the tip, -",
}
"""Name -> what it measures and its unit."""


def smax(x, k):
    """Log-sum-exp maximum of all entries of ``x`` (module notes)."""
    x = jnp.ravel(x)
    top = jax.lax.stop_gradient(jnp.max(x))
    return top + jnp.log(jnp.sum(jnp.exp(k * (x - top)))) / k


def smin(x, k):
    return -smax(-x, k)


def point_values(res, op, geometry, names) -> tuple[dict, dict]:
    """(smooth, true): name -> value at each operating point of a batched ``PumpResult``.

    ``res`` and ``op`` carry a leading batch axis; ``geometry`` is the pump's ``Geometry``.
    """
    hyd, mech = res.hydraulic, res.mechanics
    z = geometry.teeth
    sm, tr = {}, {}

    def per_point(fn):
        return jax.vmap(fn)

    if "peak_trapped_pressure" in names:
        k = SHARPNESS["peak_trapped_pressure"]

        def peak(pp, pd):
            ratio = pp[:, : 2 * z] / pd
            return smax(ratio, k), jnp.max(ratio)

        sm["peak_trapped_pressure"], tr["peak_trapped_pressure"] = per_point(peak)(
            hyd.pitch_pressures, op.p_delivery
        )
    if "cavitation" in names:
        k = SHARPNESS["cavitation"]

        def cav(pp, ps):
            x = (pp[:, : 2 * z] - ps) / u.BAR + CAVITATION_MARGIN_BAR
            return smooth.relu(-smin(x, k), 0.05), jnp.maximum(-jnp.min(x), 0.0)

        sm["cavitation"], tr["cavitation"] = per_point(cav)(hyd.pitch_pressures, op.p_suction)
    if "flow_ripple" in names:
        k = SHARPNESS["flow_ripple"]

        def ripple(q, mean):
            r = q / mean
            return smax(r, k) - smin(r, k), jnp.max(r) - jnp.min(r)

        sm["flow_ripple"], tr["flow_ripple"] = per_point(ripple)(hyd.delivered_flow, hyd.flow)
    effs = {
        "volumetric_efficiency": hyd.volumetric_efficiency,
        "hydromechanical_efficiency": mech.hydromechanical_efficiency,
        "overall_efficiency": mech.overall_efficiency,
    }
    for name, eta in effs.items():
        if name in names:
            sm[name] = tr[name] = 1.0 - eta
    if "root_stress" in names:
        y = root_strength(geometry.setup.profile).Y_FS
        sm["root_stress"] = tr["root_stress"] = jnp.full(op.speed.shape, y)
    return sm, tr

"""What a periodic steady state means to a pump engineer: flows, leakages, pressures.

:func:`steady_result` integrates one pitch from the orbit's state with samples, evaluates every
connection's flow at each sample and reduces them to a :class:`HydraulicResult` (SI). It is
pure JAX, so it jits and vmaps with the solve.

Conventions:

- The theoretical flow is V_d n with the thesis's V_d (Eq. 101-102): every tooth space's swing
  from its volume under the housing to its minimum, z sum_g (V_g,housing - V_g,min)
  (:func:`gpjax_pump.geometry.kinematics.sealed_displacement`). With a tight backlash the two
  parts of the trapped volume pump almost separately and the pump delivers more than the
  classical trapped-pair displacement (8.20 cc for ref-8.2cc against 8.53 cc by Eq. 102), so
  measured against that one eta_vol would exceed 1 at low pressure; against Eq. 102 it cannot.
- Flows are volume flows at the suction port's density (mass flow / rho(p_S, T)): the delivered
  and the suction flow then agree at steady state (conservation), and the volumetric efficiency
  is the delivered mass over the mass the displacement takes in at suction,
  ``eta_vol = m_D / (rho_S V_d n)``.
- The leakage of a path is its *power-equivalent* flow: the mean over the period of
  ``sum_c Q_c (p_from - p_to)`` over the path's connections, divided by ``p_D - p_S``. A flow
  down a chain of chambers (the tip gaps from delivery to suction) drops the whole pressure
  difference in stages, so this is exactly the flow through the chain; a Couette flow carried
  against the pressure counts negative; it is signed positive from delivery to suction, and
  the paths add up without double counting a flow that passes several gaps.
- Pressures over one revolution are those of the reference chambers V_1,0 and V_2,0; after a
  pitch chamber j is where chamber j - 1 was, so chamber 0 at ``k alpha + t`` is chamber
  ``-k mod z`` at ``t``.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .. import units as u
from . import steady as st
from . import topology as tp
from .model import Hydraulics, OperatingPoint

Array = jax.Array

# Leakage paths reported, and the flow paths of :meth:`Hydraulics.flows` each one sums.
LEAKAGE_PATHS = {
    "tip": ("tip",),
    "lateral": ("lateral",),
    "drain": ("drain",),
    "suction_delivery": ("suction_delivery",),
    "flank": ("flank", "chamber_chamber"),
    "grooves": ("groove_d", "groove_s"),
}


class HydraulicResult(eqx.Module):
    """The hydraulic steady state at one operating point (SI; batch axes lead when vmapped).

    Attributes:
        phi: shaft angles over one revolution (rad), (n,).
        chamber_pressure: gauge pressure of the reference chambers V_1,0 and V_2,0 (Pa), (2, n).
        suction_pressure, delivery_pressure: of the suction and delivery volumes (Pa), (n,).
        delivered_flow: Q_DP(phi), out of the delivery port (m^3/s), (n,).
        flow, suction_flow: mean delivered and mean suction-port flow (m^3/s).
        theoretical_flow: displacement times speed (m^3/s).
        volumetric_efficiency: flow over theoretical flow.
        flow_ripple: peak to peak of Q_DP (m^3/s).
        leakage: mean power-equivalent leakage by path (m^3/s), keys of :data:`LEAKAGE_PATHS`.
        chamber_pressure_max, chamber_pressure_min: over every chamber and angle (Pa).
        pitch_pressures: every volume's gauge pressure (Pa) over one pitch, (steps, 2z + 2), at
            phi_k = (k + 1) alpha / steps.
        solution: the :class:`~.steady.PeriodicSolution` (residual, iterations, result code).
    """

    phi: Array
    chamber_pressure: Array
    suction_pressure: Array
    delivery_pressure: Array
    delivered_flow: Array
    flow: Array
    suction_flow: Array
    theoretical_flow: Array
    volumetric_efficiency: Array
    flow_ripple: Array
    leakage: dict
    chamber_pressure_max: Array
    chamber_pressure_min: Array
    pitch_pressures: Array
    solution: st.PeriodicSolution

    @property
    def converged(self):
        return self.solution.converged


def _pitch_samples(hyd: Hydraulics, op: OperatingPoint, opts: st.SolverOptions, p0):
    """Pressures (Pa) at the ends of the pitch's uniform steps, (steps, 2z + 2)."""
    w = hyd.oil.vapour_floor
    s0 = st.to_log(p0, w)
    _, _, _, ys = st.pitch_map(hyd, op, s0, opts, sensitivity=False, samples=True)
    return st.from_log(ys, w)


def steady_result(
    hyd: Hydraulics,
    op: OperatingPoint,
    opts: st.SolverOptions,
    sol: st.PeriodicSolution,
    displacement,
    samples=None,
) -> HydraulicResult:
    """Reduce a periodic solution to the engineer's outputs (jit- and vmap-able).

    ``samples``: the pressures (Pa) of the pitch from ``sol.p0`` at the ends of its uniform
    steps, when the caller has them already (the coupled solve's last pitch); otherwise that
    pitch is integrated here.
    """
    z = hyd.teeth
    steps = opts.steps
    alpha = 2.0 * np.pi / z
    # (steps, n_cv), at phi_k = (k + 1) alpha / steps
    p = _pitch_samples(hyd, op, opts, sol.p0) if samples is None else samples
    phi_pitch = alpha * (np.arange(steps) + 1.0) / steps
    flows = jax.vmap(lambda ph, pp: hyd.flows(ph, pp, op))(jnp.asarray(phi_pitch), p)
    fluid = hyd.oil.at(op.temperature)
    rho_s = fluid.density(op.p_suction)

    # Port flows: "suction_port" runs from the external suction into the suction volume,
    # "delivery_port" from the external delivery into the delivery volume.
    q_s = flows["suction_port"][:, 0] / rho_s
    q_d = -flows["delivery_port"][:, 0] / rho_s
    flow = jnp.mean(q_d)
    suction_flow = jnp.mean(q_s)
    theoretical = displacement * op.speed / (2.0 * np.pi)

    # Power-equivalent leakage of each path (see the module notes).
    dp_sd = op.p_delivery - op.p_suction
    # No pressure difference, no leakage to speak of (and no division by zero).
    dp_sd = jnp.where(jnp.abs(dp_sd) > 1.0, dp_sd, jnp.inf)
    pe = jnp.concatenate(
        [p, jnp.broadcast_to(jnp.stack([op.p_suction, op.p_delivery]), (steps, 2))], axis=1
    )
    leak = {}
    for name, paths in LEAKAGE_PATHS.items():
        power = 0.0
        for path in paths:
            src, dst = _path_ends(z, path)
            drop = pe[:, src] - pe[:, dst]
            power = power + jnp.sum(flows[path] / rho_s * drop, axis=1)
        leak[name] = jnp.mean(power) / dp_sd

    # One revolution of the reference chambers from the pitch samples (module notes).
    k = np.repeat(np.arange(z), steps)
    t = np.tile(np.arange(steps), z)
    phi_rev = k * alpha + phi_pitch[t]
    c1 = (-k) % z
    chamber = jnp.stack([p[t, c1], p[t, z + c1]])
    q_rev = q_d[t]
    chambers = p[:, : 2 * z]
    return HydraulicResult(
        phi=jnp.asarray(phi_rev),
        chamber_pressure=chamber,
        suction_pressure=p[t, 2 * z],
        delivery_pressure=p[t, 2 * z + 1],
        delivered_flow=q_rev,
        flow=flow,
        suction_flow=suction_flow,
        theoretical_flow=theoretical,
        volumetric_efficiency=flow / theoretical,
        flow_ripple=jnp.max(q_d) - jnp.min(q_d),
        leakage=leak,
        chamber_pressure_max=jnp.max(chambers),
        chamber_pressure_min=jnp.min(chambers),
        pitch_pressures=p,
        solution=sol,
    )


def _path_ends(z: int, path: str):
    """(from, to) index arrays of a path into [p_cv..., p_S_ext, p_D_ext]."""
    orifice, laminar = tp.connections(z)
    if path == "flank":
        return orifice["flank"]
    table = orifice if path in orifice else laminar
    return table[path]


def to_engineering(res: HydraulicResult) -> dict:
    """The JSON-ready scalars of one (unbatched) result, engineering units in the keys."""
    sol = res.solution
    code = int(sol.result)
    return {
        "flow_lpm": float(res.flow) / u.LPM,
        "suction_flow_lpm": float(res.suction_flow) / u.LPM,
        "theoretical_flow_lpm": float(res.theoretical_flow) / u.LPM,
        "volumetric_efficiency": float(res.volumetric_efficiency),
        "leakage_lpm": {k: float(v) / u.LPM for k, v in res.leakage.items()},
        "chamber_pressure_max_bar": float(res.chamber_pressure_max) / u.BAR,
        "chamber_pressure_min_bar": float(res.chamber_pressure_min) / u.BAR,
        "flow_ripple_lpm": float(res.flow_ripple) / u.LPM,
        "converged": bool(code == st.CONVERGED),
        "result": st.RESULT_MESSAGES[code],
        "residual_bar": float(sol.residual),
        "iterations": int(sol.iterations),
    }

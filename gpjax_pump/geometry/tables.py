"""Geometry tables over the shaft angle, and their smooth periodic interpolation.

The mesh quantities of the reference chambers (:mod:`.chambers`) are computed on a uniform grid
of ``numerics.table_points`` angles per revolution and at ``numerics.centre_distance_nodes``
effective centre distances. They are read back by a periodic cubic spline in phi (C2, so
dV/dphi comes from the interpolant and the ODE sees no kinks) and by Lagrange interpolation in
the centre distance (a low-degree polynomial through few nodes: smooth, and the dependence on I
is nearly linear over the tens of micrometres micromotion spans).

Only the angles where the reference chambers can meet the other gear or a relief groove need the
full computation (about a third of a revolution); elsewhere the chamber is a plain tooth space
and a light evaluation suffices. Which angles those are is decided from the nominal geometry with
a generous margin and checked.

Quantities whose physics has a corner (a throat closing, a groove's overlap reaching its
cross-section) are tabulated raw; the corner is applied after interpolation, smoothly, so the
spline never has to follow a kink.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..pump.model import Pump, anonymous
from . import chambers as ch
from .smooth import smoothstep

Array = jax.Array

# Column layout of the mesh table (per centre-distance node, per angle).
_GEAR_COLUMNS = (
    "volume",
    "radial_d",
    "arc_d",
    "radial_s",
    "arc_s",
    "groove_d",
    "groove_s",
)
COLUMNS = (
    tuple(f"{c}_1" for c in _GEAR_COLUMNS)
    + tuple(f"{c}_2" for c in _GEAR_COLUMNS)
    + ("throat_c", "throat_b", "conn_c", "conn_b", "flank_radius", "weight_c", "weight_b")
    + tuple(f"load_1_{k}_{q}" for k in ch.LOAD_CLASSES for q in ("fx", "fy", "m"))
    + tuple(f"load_2_{k}_{q}" for k in ch.LOAD_CLASSES for q in ("fx", "fy", "m"))
    + ("lateral_mask_1", "lateral_mask_2")
)
COL = {name: i for i, name in enumerate(COLUMNS)}


_N_SAMPLED = len(COLUMNS) - 2  # the lateral masks are derived from the volumes afterwards


def _row(sm: ch.MeshSample) -> Array:
    vals = []
    for g in (1, 2):
        for c in _GEAR_COLUMNS:
            vals.append(getattr(sm, f"{c}_{g}"))
    vals += [sm.throat_c, sm.throat_b, sm.conn_c, sm.conn_b, sm.flank_radius, sm.weight_c]
    vals += [sm.weight_b]
    return jnp.concatenate([jnp.stack(vals), sm.loads_1.reshape(-1), sm.loads_2.reshape(-1)])


def periodic_spline_m(y, h):
    """Second derivatives of the periodic cubic spline through y (N, ...) on spacing h (FFT)."""
    n = y.shape[0]
    k = np.arange(n)
    c = np.cos(2.0 * np.pi * k / n)
    lhs = (4.0 + 2.0 * c) / 6.0
    rhs_factor = (2.0 * c - 2.0) / h**2
    yh = jnp.fft.fft(y, axis=0)
    shape = (n,) + (1,) * (y.ndim - 1)
    m = jnp.fft.ifft(yh * jnp.asarray(rhs_factor / lhs).reshape(shape), axis=0)
    return jnp.real(m)


def spline_eval(y, m, h, phi):
    """Value and d/dphi of the periodic spline (y, m on a grid of spacing h) at angles phi.

    ``y`` and ``m`` are (N, C); ``phi`` any shape; returns (phi.shape + (C,)) twice.
    """
    n = y.shape[0]
    u = phi / h
    # Not floor(u): jitted and batched over angles with the derivative, an angle exactly on a
    # knot can come back as the previous knot's row (4 % of a chamber volume, at 30 of the 984
    # stage nodes of a pitch). The nudge puts every knot at the start of its own
    # interval; t may then be -1e-9, which the cubic takes in its stride.
    fl = jnp.floor(u + 1e-9)
    t = (u - fl)[..., None]
    i0 = jnp.mod(fl.astype(jnp.int64), n)
    i1 = jnp.mod(i0 + 1, n)
    y0, y1, m0, m1 = y[i0], y[i1], m[i0], m[i1]
    s = 1.0 - t
    val = s * y0 + t * y1 + (h * h / 6.0) * ((s**3 - s) * m0 + (t**3 - t) * m1)
    der = (y1 - y0) / h + (h / 6.0) * ((1.0 - 3.0 * s**2) * m0 + (3.0 * t**2 - 1.0) * m1)
    return val, der


def lagrange_weights(nodes, x):
    """Weights of the Lagrange polynomial through ``nodes`` (static numpy) at x."""
    w = []
    for i, xi in enumerate(nodes):
        term = 1.0
        for j, xj in enumerate(nodes):
            if j != i:
                term = term * (x - xj) / (xi - xj)
        w.append(term)
    return jnp.stack(w)


class GeometryTables(eqx.Module):
    """The mesh tables of one pump: values and spline second derivatives per centre distance.

    ``values`` and ``curvature`` are (n_I, N, C) with columns ``COLUMNS``; ``centre_distances``
    (n_I,) the nodes (static offsets from the nominal distance, in metres, plus the nominal
    distance as an array so that gradients reach it). The grid is phi_k = k 2 pi / N.
    """

    values: Array
    curvature: Array
    nominal: Array
    offsets: tuple = eqx.field(static=True)
    points: int = eqx.field(static=True)
    teeth: int = eqx.field(static=True)
    window: tuple = eqx.field(static=True)

    @property
    def step(self) -> float:
        return 2.0 * np.pi / self.points

    def at_distance(self, centre_distance):
        """(N, C) values and curvatures interpolated to one centre distance."""
        w = lagrange_weights(np.asarray(self.offsets), centre_distance - self.nominal)
        vals = jnp.tensordot(w, self.values, axes=1)
        curv = jnp.tensordot(w, self.curvature, axes=1)
        return vals, curv

    def column(self, name: str, centre_distance=None):
        """One column over the grid at a centre distance (nominal by default)."""
        cd = self.nominal if centre_distance is None else centre_distance
        vals, _ = self.at_distance(cd)
        return vals[:, COL[name]]


def window_indices(pump: Pump, n: int | None = None) -> np.ndarray:
    """Grid indices where the reference chambers may meet the other gear or a groove.

    Needs the pump's numbers as concrete values. A geometry built inside a trace in its design
    keys (a gradient with respect to the profile shift or a groove width) takes its window from
    :func:`envelope_window` of the concrete pumps it may become, so that the window (a static
    index set: the tables' program depends on it) stays the same as the numbers move.

    The reference space of gear 1 is centred at pi/2 - pi/z + phi (gear 2's half a pitch later):
    it can touch the lens or a groove while its sector overlaps the angles within
    ``reach`` of the line of centres, with reach the larger of the lens corner and the grooves'
    far corner, as seen from the gear centre, plus one pitch of margin.
    """
    n = pump.numerics.table_points if n is None else n
    z = pump.gears.teeth
    alpha = 2.0 * np.pi / z
    m = float(pump.gears.module)
    r_a = 0.5 * m * z + (float(pump.tool.dedendum_coeff) + float(pump.gears.profile_shift)) * m
    level = 0.5 * float(pump.gears.centre_distance)
    lens = np.arccos(min(level / r_a, 1.0))
    groove_w = max(float(pump.grooves.delivery.width), float(pump.grooves.suction.width))
    y_lo = max(level - 0.5 * groove_w, 1e-4)
    groove = np.arccos(min(y_lo / r_a, 1.0))
    reach = max(lens, groove) + 0.5 * alpha + np.radians(5.0)
    phi = np.arange(n) * 2.0 * np.pi / n
    centres = [np.pi / 2 - alpha / 2 + phi, np.pi / 2 - alpha + phi]
    near = np.zeros(n, dtype=bool)
    for c in centres:
        d = np.angle(np.exp(1j * (c - np.pi / 2)))
        near |= np.abs(d) <= reach
    return np.nonzero(near)[0]


def envelope_window(pumps) -> tuple[int, ...]:
    """The union of :func:`window_indices` over concrete pumps (e.g. the corners of a design
    space): a window that holds for every pump between them, the reach growing monotonically
    with the tip radius and the groove widths."""
    pumps = list(pumps)
    idx = set()
    for p in pumps:
        idx.update(int(i) for i in window_indices(p))
    return tuple(sorted(idx))


def _lateral_masks(values, shift, far_idx):
    """Where the lateral gap between chambers i and i+1 leaks (thesis §2.6.2): only while both
    are at their largest volume, under the housing. Smoothly over the top 2 % of the volume."""
    out = []
    for g in (1, 2):
        v = values[..., COL[f"volume_{g}"]]
        v_max = v[:, far_idx[0]][:, None]
        tol = 0.02 * v_max

        def full(x, v_max=v_max, tol=tol):
            return smoothstep(2.0 * (x - v_max) / tol + 1.0)

        out.append(full(v) * full(jnp.roll(v, shift, axis=1)))
    return jnp.stack(out, axis=-1)


def build_tables(
    pump: Pump, setup: ch.MeshSetup | None = None, window: tuple[int, ...] | None = None
) -> GeometryTables:
    """Build the mesh tables of a pump (jit-compiled; differentiable in its parameters).

    ``window``: the grid indices to cut with the other gear and the grooves (default
    :func:`window_indices` of ``pump``, which needs concrete numbers; give one, e.g. from
    :func:`envelope_window`, to build inside a trace in the tooth or groove dimensions).
    """
    nu = pump.numerics
    n = nu.table_points
    z = pump.gears.teeth
    if n % (2 * z) != 0:
        raise ValueError(
            f"numerics.table_points = {n}: must be a multiple of 2 z = {2 * z} so that the "
            "chambers' shifts fall on the grid"
        )
    n_i = nu.centre_distance_nodes
    span = nu.centre_distance_span
    offsets = tuple(float(v) for v in np.linspace(-0.25 * span, span, n_i))
    win = window_indices(pump, n) if window is None else np.asarray(window, dtype=int)
    if win.size == 0 or win.min() < 0 or win.max() >= n:
        raise ValueError(f"window: indices must lie in [0, {n}), got {win.size} indices")
    far = np.setdiff1d(np.arange(n), win)
    return _build(pump, setup, offsets, tuple(int(i) for i in win), tuple(int(i) for i in far))


@eqx.filter_jit
def _build_jit(pump, setup, offsets, win, far):
    n = pump.numerics.table_points
    h = 2.0 * np.pi / n
    phi = jnp.arange(n) * h
    win_idx = np.asarray(win)
    far_idx = np.asarray(far)
    nominal = pump.gears.centre_distance

    def mesh_rows(cd):
        return jax.lax.map(lambda p: _row(ch.sample(setup, p, cd)), phi[win_idx], batch_size=16)

    far_rows = jax.lax.map(
        lambda p: _row(ch.sample(setup, p, nominal, mesh=False)), phi[far_idx], batch_size=64
    )
    rows = jax.vmap(mesh_rows)(nominal + jnp.asarray(offsets))
    values = jnp.zeros((len(offsets), n, rows.shape[-1]))
    values = values.at[:, win_idx].set(rows).at[:, far_idx].set(far_rows[None])
    values = jnp.concatenate([values, _lateral_masks(values, n // pump.gears.teeth, far_idx)], -1)
    curv = jax.vmap(lambda v: periodic_spline_m(v, h))(values)
    return values, curv


def _build(pump, setup, offsets, win, far) -> GeometryTables:
    setup = ch.mesh_setup(pump) if setup is None else setup
    values, curv = _build_jit(anonymous(pump), setup, offsets, win, far)
    return GeometryTables(
        values=values,
        curvature=curv,
        nominal=pump.gears.centre_distance,
        offsets=offsets,
        points=pump.numerics.table_points,
        teeth=pump.gears.teeth,
        window=win,
    )

"""Which control volumes each flow path of the chamber model joins, and the bookkeeping built on it.

The model has n = 2z + 2 control volumes, indexed

    0 .. z-1        V_1,i, the tooth spaces of gear 1 (chamber i + 1 trails chamber i),
    z .. 2z-1       V_2,i, those of gear 2 (V_2,i faces V_1,i across the contact throat,
                    V_2,i-1 across the flank gap),
    2z, 2z+1        the suction and the delivery volume,

and two indices more stand for the fixed pressures outside the ports: 2z+2 the external
suction and 2z+3 the external delivery pressure. They are ends of a path but no state.

A *path* is one connection from a volume a to a volume b, its mass flow positive from a to b. The
paths come in named *groups* of one kind (all radial gaps to delivery, all tip gaps, ...), and
two families by the law that carries them: the orifice paths and the laminar paths
(:func:`connections`). Each family's flows are one flat array, the groups one after another in
the order of :func:`connections`, the instances of a group in its order there; :func:`layout`
turns the groups into those slices and the flat (from, to) index arrays.

Several paths join the same two volumes (a radial gap and a groove, a tip gap and the lateral
gap beside it, the flank orifice and its curved-flank law), and the oil's laws at a
connection's mean pressure are the right-hand side's most expensive part; so the right-hand
side evaluates them once per distinct *pair* of volumes (99 pairs for z = 12, of 207 paths) and
spreads them over the paths (:func:`per_path`). :data:`PAIR_SIZES` lists the pair groups,
:data:`ORIFICE_PAIRS` and :data:`LAMINAR_PAIRS` name each path group's pair group.

The functions that touch the state (:func:`pair_pressures`, :func:`net_inflow`) are written with
slices rather than with gathers or the incidence matrix: in XLA on the CPU a gather costs more
than the arithmetic here, and a dense matrix product would be most of the Jacobian's cost.
``tests/test_hydraulics.py`` checks each against the plain gather or incidence matrix that
:func:`connections` implies.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

__all__ = [
    "LAMINAR_PAIRS",
    "ORIFICE_PAIRS",
    "PAIR_SIZES",
    "connections",
    "jacobian_scatter",
    "layout",
    "net_inflow",
    "pair_pressures",
    "pair_slices",
    "per_path",
]


def connections(z: int):
    """Every path's (from, to) control-volume indices: (orifice groups, laminar groups).

    Each is a dict from a group's name to a pair of index arrays of equal length, one entry per
    path of the group (indices as in the module docstring). The dicts' order is the order of
    the flat flow arrays.
    """
    i = np.arange(z)
    ch = np.arange(2 * z)
    s, d, es, ed = 2 * z, 2 * z + 1, 2 * z + 2, 2 * z + 3
    orifice = {
        "radial_d": (np.full(2 * z, d), ch),
        "radial_s": (np.full(2 * z, s), ch),
        "groove_d": (np.full(2 * z, d), ch),
        "groove_s": (np.full(2 * z, s), ch),
        "chamber_chamber": (z + i, i),  # V_2,i -> V_1,i
        "flank": (z + (i - 1) % z, i),  # V_2,i-1 -> V_1,i
        "suction_port": (np.array([es]), np.array([s])),
        "delivery_port": (np.array([ed]), np.array([d])),
    }
    laminar = {
        "tip": (np.r_[(i + 1) % z, z + (i + 1) % z], ch),  # chamber i+1 -> chamber i
        "lateral": (np.r_[(i + 1) % z, z + (i + 1) % z], ch),
        "drain": (np.full(2 * z, s), ch),
        "suction_delivery": (np.array([s]), np.array([d])),
        "flank_curved": (z + (i - 1) % z, i),
    }
    return orifice, laminar


def layout(groups):
    """(slices, src, dst) of one family of :func:`connections`: each group's ``(start, stop)``
    in the family's flat flow array, and the (from, to) indices of every path in that order."""
    slices, src, dst = {}, [], []
    k = 0
    for name, (a, b) in groups.items():
        slices[name] = (k, k + len(a))
        k += len(a)
        src.append(a)
        dst.append(b)
    return slices, np.concatenate(src), np.concatenate(dst)


# The distinct pairs of volumes, by group: how many per tooth (0: a single pair), in the order
# of :func:`pair_pressures`.
PAIR_SIZES = {
    "delivery_chamber": 2,  # x z: delivery volume -> each chamber
    "suction_chamber": 2,  # x z: suction volume -> each chamber
    "throat": 1,  # x z: V_2,i -> V_1,i
    "flank": 1,  # x z: V_2,i-1 -> V_1,i
    "suction_port": 0,  # one: external suction -> suction volume
    "delivery_port": 0,
    "tip": 2,  # x z: chamber i+1 -> chamber i, both gears
    "suction_delivery": 0,
}
# The pair group of each orifice path group, in the order of :func:`connections`.
ORIFICE_PAIRS = (
    "delivery_chamber",  # radial_d
    "suction_chamber",  # radial_s
    "delivery_chamber",  # groove_d
    "suction_chamber",  # groove_s
    "throat",  # chamber_chamber
    "flank",  # flank
    "suction_port",
    "delivery_port",
)
# The pair group of each laminar path group: tip, lateral, drain, suction_delivery, flank_curved.
LAMINAR_PAIRS = ("tip", "tip", "suction_chamber", "suction_delivery", "flank")


def pair_slices(z: int):
    """Each pair group's ``(start, stop)`` in the per-pair arrays of :func:`pair_pressures`."""
    out, k = {}, 0
    for name, per_tooth in PAIR_SIZES.items():
        n = per_tooth * z if per_tooth else 1
        out[name] = (k, k + n)
        k += n
    return out


def pair_pressures(p, p_suction, p_delivery, z: int):
    """(from, to) pressures of every distinct pair, in the order of :data:`PAIR_SIZES`, from the
    state ``p`` of the n volumes and the external port pressures."""
    g1, g2 = p[:z], p[z : 2 * z]
    chambers = p[: 2 * z]
    ps, pd = p[2 * z], p[2 * z + 1]
    src = jnp.concatenate(
        [
            jnp.broadcast_to(pd, (2 * z,)),
            jnp.broadcast_to(ps, (2 * z,)),
            g2,
            jnp.roll(g2, 1),
            jnp.stack([p_suction, p_delivery]),
            jnp.roll(g1, -1),
            jnp.roll(g2, -1),
            ps[None],
        ]
    )
    dst = jnp.concatenate([chambers, chambers, g1, g1, jnp.stack([ps, pd]), chambers, pd[None]])
    return src, dst


def per_path(x, z: int, pairs):
    """A per-pair array ``x`` spread over the paths of a family whose groups have the pair
    groups ``pairs`` (:data:`ORIFICE_PAIRS` or :data:`LAMINAR_PAIRS`)."""
    sl = pair_slices(z)
    return jnp.concatenate([x[sl[name][0] : sl[name][1]] for name in pairs])


def net_inflow(m_o, m_l, z: int):
    """Net mass inflow of every control volume from the flat orifice and laminar path flows
    (each from its source to its destination, as :func:`connections` says): the product with
    the paths' incidence matrix."""
    n2 = 2 * z
    radial_d, radial_s = m_o[:n2], m_o[n2 : 2 * n2]
    groove_d, groove_s = m_o[2 * n2 : 3 * n2], m_o[3 * n2 : 4 * n2]
    k = 4 * n2
    throat, flank = m_o[k : k + z], m_o[k + z : k + 2 * z]
    port_s, port_d = m_o[k + 2 * z], m_o[k + 2 * z + 1]
    tip, lateral, drain = m_l[:n2], m_l[n2 : 2 * n2], m_l[2 * n2 : 3 * n2]
    sd, flank_curved = m_l[3 * n2], m_l[3 * n2 + 1 : 3 * n2 + 1 + z]
    ahead = tip + lateral  # chamber i+1 -> chamber i of the same gear
    a1, a2 = ahead[:z], ahead[z:]
    across = flank + flank_curved  # V_2,i-1 -> V_1,i
    gear_1 = throat + across + a1 - jnp.roll(a1, 1)
    gear_2 = -throat - jnp.roll(across, -1) + a2 - jnp.roll(a2, 1)
    chambers = radial_d + radial_s + groove_d + groove_s + drain + jnp.concatenate([gear_1, gear_2])
    suction = port_s - jnp.sum(radial_s) - jnp.sum(groove_s) - jnp.sum(drain) - sd
    delivery = port_d - jnp.sum(radial_d) - jnp.sum(groove_d) + sd
    return jnp.concatenate([chambers, jnp.stack([suction, delivery])])


def jacobian_scatter(z: int):
    """Where each path's partial derivatives land in d(net inflow)/dp: (flat indices into an
    n x n matrix plus one slot, n * n, for the terms of an external end, which is no state;
    their signs). A path's flow m(p_a, p_b) from a to b adds dm/dp_a to (b, a) and dm/dp_b to
    (b, b), and takes them from (a, a) and (a, b). The values to scatter are the orifice then
    the laminar paths' dm/dp_a, the same for dm/dp_b, then both again."""
    n = 2 * z + 2
    orifice, laminar = connections(z)
    _, o_src, o_dst = layout(orifice)
    _, l_src, l_dst = layout(laminar)
    a, b = np.concatenate([o_src, l_src]), np.concatenate([o_dst, l_dst])
    inner = a < n
    flat = [b * n + a, b * n + b, a * n + a, a * n + b]
    keep = [inner, np.ones_like(inner), inner, inner]
    rows_cols = np.concatenate([np.where(k, f, n * n) for f, k in zip(flat, keep, strict=True)])
    sign = np.concatenate([np.ones(2 * a.size), -np.ones(2 * a.size)])
    return rows_cols, sign

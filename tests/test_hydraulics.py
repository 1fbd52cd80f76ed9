"""The hydraulic steady state: conservation, the zero-leakage limit against kinematics, trends,
batching, both flank formulations, and failure reporting.

One model of ref-8.2cc is built per pytest run (tests/_shared.py) and every solve goes through the
same jitted function, so the compilations are paid once: a single point, one batch shape, and
flank Formulation 2 (a static switch).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _shared import built_geometry, ideal_hydraulics

import gpjax_pump.cli as cli
from gpjax_pump import solver as sim
from gpjax_pump import units as u
from gpjax_pump.geometry import gaps
from gpjax_pump.hydraulics import integrate as ig
from gpjax_pump.hydraulics import model as hm
from gpjax_pump.hydraulics import steady as st
from gpjax_pump.hydraulics import topology as tp
from gpjax_pump.hydraulics.results import to_engineering
from gpjax_pump.pump.errors import PumpFileError
from gpjax_pump.pump.loader import load_pump


@pytest.fixture(scope="module")
def model(reference_pumps):
    pump = reference_pumps["ref-8.2cc"]
    return sim.build_model(pump, geometry=built_geometry(pump))


def _geometry_with_bores_of(model, pump):
    """``model``'s geometry with the bores of ``pump`` (for ref-8.2cc-new, circular): the
    tables do not see the bore, and the hydraulics built on it share the compiled solve."""
    return eqx.tree_at(lambda g: g.bores, model.geometry, gaps.bores(pump, model.geometry.r_a))


def _point(n, p, t=40.0, s=0.0):
    return sim.operating_point(n, p, s, t)


@pytest.fixture(scope="module")
def nominal(model):
    return sim.solve_hydraulics(model, _point(2000.0, 150.0))


# --- conservation -----------------------------------------------------------------------------


def test_converged_and_ports_balance(nominal):
    res = nominal
    assert bool(res.converged)
    assert float(res.solution.residual) <= 1e-4
    # Mass in at suction equals mass out at delivery (both as volume at suction density).
    assert abs(float(res.flow) / float(res.suction_flow) - 1.0) < 1e-3


def test_each_chamber_balances_over_the_period(model, nominal):
    """Over a revolution every chamber returns to its state, so the time integral of its net
    mass inflow vanishes: by the pitch shift, that integral is the sum over all chambers of one
    pitch. Compare with the mass a chamber exchanges, and with its own mass change rho V."""
    hyd = model.hydraulics
    op = _point(2000.0, 150.0)
    opts = model.options
    z = hyd.teeth
    alpha = 2.0 * np.pi / z
    p = nominal.pitch_pressures
    phi = alpha * (np.arange(opts.steps) + 1.0) / opts.steps
    net = jax.vmap(lambda a, pp: hyd.flows(a, pp, op)["net"])(jnp.asarray(phi), p)
    per_chamber = np.asarray(jnp.sum(net[:, : 2 * z], axis=1))  # kg/s, rectangle rule
    exchanged = np.asarray(jnp.sum(jnp.abs(net[:, : 2 * z]), axis=1))
    assert abs(per_chamber.mean()) < 1e-3 * exchanged.mean()
    # The ODE's mass balance: d(rho V)/dt of a chamber equals its net inflow (finite
    # differences of the integrated pressures against the flows, mid-step).
    fluid = hyd.oil.at(op.temperature)
    vol = jax.vmap(lambda a: hyd.volumes(a)[0])(jnp.asarray(phi))
    mass = np.asarray(fluid.density(p) * vol)[:, :z]
    dm = (mass[2:] - mass[:-2]) / (2.0 * alpha / opts.steps) * float(op.speed)
    flow = np.asarray(net)[1:-1, :z]
    scale = np.abs(flow).max()
    smooth = np.abs(np.diff(flow, 2, axis=0)).max(axis=0) < 0.05 * scale
    err = np.abs(dm - flow)[:, smooth]
    assert np.median(err) < 1e-3 * scale


@pytest.mark.parametrize("z", [9, 12])
def test_flow_bookkeeping_follows_the_connection_layout(z):
    """The right-hand side builds each path's end pressures from slices of the state, once
    per distinct pair of volumes, and sums the flows into the volumes with slices too. Both
    must be what the layout of ``topology.connections`` (from, to) says: here against gathers of the
    same pressures and against the incidence matrix built from that layout."""
    rng = np.random.default_rng(z)
    p = jnp.asarray(rng.normal(size=2 * z + 2))
    p_s, p_d = jnp.asarray(rng.normal()), jnp.asarray(rng.normal())
    ext = np.concatenate([np.asarray(p), [float(p_s), float(p_d)]])
    src, dst = tp.pair_pressures(p, p_s, p_d, z)
    n_cv = 2 * z + 2
    pairs_of = (tp.ORIFICE_PAIRS, tp.LAMINAR_PAIRS)
    for groups, pairs in zip(tp.connections(z), pairs_of, strict=True):
        _, a, b = tp.layout(groups)
        np.testing.assert_array_equal(np.asarray(tp.per_path(src, z, pairs)), ext[a])
        np.testing.assert_array_equal(np.asarray(tp.per_path(dst, z, pairs)), ext[b])
    layouts = [tp.layout(g) for g in tp.connections(z)]
    flows = [rng.normal(size=len(a)) for _, a, _ in layouts]
    expected = np.zeros(n_cv)
    for (_, a, b), m in zip(layouts, flows, strict=True):
        for k in range(len(a)):
            if a[k] < n_cv:
                expected[a[k]] -= m[k]
            if b[k] < n_cv:
                expected[b[k]] += m[k]
    net = np.asarray(tp.net_inflow(jnp.asarray(flows[0]), jnp.asarray(flows[1]), z))
    np.testing.assert_allclose(net, expected, rtol=0, atol=1e-12)


@pytest.mark.parametrize("z", [9, 12])
def test_jacobian_scatter_follows_the_connection_layout(z):
    """Each path's two partial derivatives land where the layout's (from, to) says: here
    against the net inflow's Jacobian built entry by entry from the layout."""
    n = 2 * z + 2
    layouts = [tp.layout(g) for g in tp.connections(z)]
    a = np.concatenate([src for _, src, _ in layouts])
    b = np.concatenate([dst for _, _, dst in layouts])
    rng = np.random.default_rng(z)
    da, db = rng.normal(size=a.size), rng.normal(size=a.size)
    expected = np.zeros((n, n))
    for k in range(a.size):
        for end, d in ((a[k], da[k]), (b[k], db[k])):
            if end < n:  # an external end has no state
                expected[b[k], end] += d
                if a[k] < n:
                    expected[a[k], end] -= d
    idx, sign = tp.jacobian_scatter(z)
    vals = np.concatenate([da, db, da, db]) * sign
    got = np.zeros(n * n + 1)
    np.add.at(got, idx, vals)
    np.testing.assert_allclose(got[:-1].reshape(n, n), expected, rtol=0, atol=1e-12)


def test_assembled_jacobian_matches_forward_mode(model):
    """The integrator's assembled Jacobian of the log-state right-hand side against
    ``jax.jacfwd`` of the right-hand side itself, over the pitch and over states from
    cavitating (the air floor and the clip) to far above delivery."""
    hyd = model.hydraulics
    nodes, _ = ig.step_nodes(hyd.node, 0.0, 2 * np.pi / hyd.teeth, 12)
    pick = jax.tree_util.tree_map(lambda x: x[:, 1], nodes)

    def one(nd, s, op):
        f = st.log_rhs(hyd, op)
        return jax.jacfwd(lambda y: f(nd, y))(s), f(nd, s), *st.log_jacobian(hyd, op)(nd, s)

    both = jax.jit(jax.vmap(one, in_axes=(0, 0, None)))
    rng = np.random.default_rng(3)
    for n_rpm, p_bar, t in ((2000.0, 150.0, 40.0), (500.0, 250.0, 20.0), (3500.0, 20.0, 90.0)):
        op = _point(n_rpm, p_bar, t)
        s0 = np.asarray(st.initial_guess(hyd, op))
        states = s0 + rng.normal(0.0, 2.0, size=(pick.volume.shape[0], s0.size))
        states[0, :4] = -25.0  # below the clip
        ref, f_ref, f_got, jac = both(pick, jnp.asarray(states), op)
        np.testing.assert_allclose(np.asarray(f_got), np.asarray(f_ref), rtol=1e-12, atol=0)
        for r, j in zip(np.asarray(ref), np.asarray(jac), strict=True):
            np.testing.assert_allclose(j, r, rtol=1e-10, atol=1e-12 * np.abs(r).max())


# --- the zero-leakage limit against kinematics ------------------------------------------------


def test_zero_leakage_limit_matches_kinematics(model):
    ideal_hyd, q_kin = ideal_hydraulics(model.hydraulics)
    ideal = eqx.tree_at(lambda m: m.hydraulics, model, ideal_hyd)
    n_rpm = 1000.0
    res = sim.solve_hydraulics(ideal, _point(n_rpm, 2.0))
    assert bool(res.converged)
    omega = n_rpm * u.RPM
    # The kinematic mean is the Eq. 102 displacement, independently of the ODE.
    q_mean = float(np.mean(q_kin)) * omega
    eq102 = float(model.geometry.sealed_displacement) * omega / (2.0 * np.pi)
    assert abs(q_mean / eq102 - 1.0) < 2e-3
    # Ideal gaps and grooves deliver the swept volume (the model's basis is its own ISO 8426
    # displacement, with its leakages; this is against Eq. 102).
    assert abs(float(res.flow) / eq102 - 1.0) < 5e-3
    # The ripple: the first two harmonics of the tooth frequency against the kinematic ones
    # (the peak to peak is dominated by the narrow dip where a chamber switches ports, which a
    # finite groove ramp rounds off: 0.478 against 0.421 L/min kinematic).
    steps = res.phi.shape[0] // 12
    q_model = np.asarray(res.delivered_flow)[:steps]
    h_model = np.abs(np.fft.rfft(q_model))[1:3] / steps
    h_kin = np.abs(np.fft.rfft(q_kin * omega))[1:3] / q_kin.shape[0]
    np.testing.assert_allclose(h_model, h_kin, rtol=0.05)


# --- trends and batching ------------------------------------------------------------------------

GRID = [  # (rpm, bar, degC)
    (2000.0, 50.0, 40.0),
    (2000.0, 250.0, 40.0),
    (1000.0, 150.0, 40.0),
    (3000.0, 150.0, 40.0),
    (2000.0, 150.0, 30.0),
    (2000.0, 150.0, 60.0),
]


@pytest.fixture(scope="module")
def batch(model):
    a = np.asarray(GRID)
    return sim.solve_hydraulics(model, _point(a[:, 0], a[:, 1], a[:, 2]))


def test_batch_converges_and_matches_single_solves(model, batch, nominal):
    assert bool(jnp.all(batch.converged))
    for k in (0, 3):
        single = sim.solve_hydraulics(model, _point(*GRID[k]))
        for name in ("flow", "volumetric_efficiency", "chamber_pressure_max", "flow_ripple"):
            a, b = float(getattr(batch, name)[k]), float(getattr(single, name))
            assert abs(a / b - 1.0) < 1e-9, name


def test_volumetric_efficiency_trends(batch):
    eta = np.asarray(batch.volumetric_efficiency)
    assert np.all((eta > 0.0) & (eta <= 1.0))
    assert eta[1] < eta[0]  # falls with delivery pressure
    assert eta[3] > eta[2]  # rises with speed
    assert eta[5] < eta[4]  # falls from 30 C to 60 C (thinner oil leaks more)
    leak = {k: np.asarray(v) for k, v in batch.leakage.items()}
    for name in ("tip", "lateral", "drain", "suction_delivery"):
        assert leak[name][1] > leak[name][0], name  # more pressure, more leakage


def test_lateral_gap_flow_scales_with_gap_cubed(model, nominal, reference_pumps):
    """Across a given pressure field, the Poiseuille flow of every lateral gap goes as h_lat^3
    (Eq. 80-85), through the whole chain from pump file to connection flows."""
    pump = reference_pumps["ref-8.2cc"]
    h = float(pump.lateral_gap.height)
    op = _point(2000.0, 150.0)
    p0 = nominal.solution.p0
    flows = []
    for factor in (1.0, 1.5):
        p2 = eqx.tree_at(lambda p: p.lateral_gap.height, pump, jnp.asarray(h * factor))
        hyd = hm.hydraulics(p2, model.geometry)
        hyd = eqx.tree_at(lambda t: t.lat_fv, hyd, 0.0 * hyd.lat_fv)
        flows.append(np.asarray(hyd.flows(0.1, p0, op)["lateral"]))
    big = np.abs(flows[0]) > 1e-3 * np.abs(flows[0]).max()
    assert big.sum() >= 4
    np.testing.assert_allclose(flows[1][big] / flows[0][big], 1.5**3, rtol=1e-9)


def test_lateral_leakage_grows_faster_than_the_gap(model, nominal, reference_pumps):
    """In the pump, the net lateral leakage grows with h_lat, but slower than h_lat^3: oil
    leaking back toward suction pressurises the chambers travelling the other way, which carry
    part of it back to delivery (the closing note gives the exponent)."""
    pump = reference_pumps["ref-8.2cc"]
    h = float(pump.lateral_gap.height)
    p2 = eqx.tree_at(lambda p: p.lateral_gap.height, pump, jnp.asarray(1.5 * h))
    m2 = eqx.tree_at(lambda m: m.hydraulics, model, hm.hydraulics(p2, model.geometry))
    res = sim.solve_hydraulics(m2, _point(2000.0, 150.0))
    assert bool(res.converged)
    ratio = float(res.leakage["lateral"]) / float(nominal.leakage["lateral"])
    assert 1.5 < ratio < 1.5**3, ratio
    assert float(res.volumetric_efficiency) < float(nominal.volumetric_efficiency)


def test_flank_formulations_differ_as_the_thesis_appendix_says(model, nominal, reference_pumps):
    """Appendix A: Formulation 2 (orifice, c_q,max 0.7) lets more oil through the flank gap
    than Formulation 1, so the volumetric efficiency and the meshing-zone peak pressure are
    lower; and within Formulation 2, a smaller c_q,max raises both."""
    pump = load_pump("ref-8.2cc", ["leakage.flank.formulation=2"])
    geo = model.geometry

    def solve_with(cq):
        p = eqx.tree_at(lambda q: q.leakage.flank.cq_max, pump, jnp.asarray(cq))
        m = eqx.tree_at(lambda m: m.hydraulics, model, hm.hydraulics(p, geo))
        return sim.solve_hydraulics(m, _point(2000.0, 150.0))

    f2 = solve_with(0.7)
    f2_low = solve_with(0.3)
    assert bool(f2.converged) and bool(f2_low.converged)
    assert float(f2.volumetric_efficiency) < float(nominal.volumetric_efficiency)
    assert float(f2.chamber_pressure_max) < float(nominal.chamber_pressure_max)
    assert float(f2_low.volumetric_efficiency) > float(f2.volumetric_efficiency)
    assert float(f2_low.chamber_pressure_max) > float(f2.chamber_pressure_max)


# --- failure, inputs and the command line -------------------------------------------------------


def test_trapped_peak_stays_below_the_state_bound(model):
    """At high speed and low delivery pressure the trapped volume peaks at many times the
    delivery pressure. The solver's state bound (which also caps the pressure the right-hand
    side sees) must lie above that peak, or it falsifies the orbit; at 3500 rpm, 50 bar, 30 C
    the peak is about 600 bar, above a bound of 4 p_D + 200 bar."""
    op = _point(3500.0, 50.0, t=30.0)
    res = sim.solve_hydraulics(model, op)
    assert bool(res.converged)
    peak = float(res.chamber_pressure_max)
    assert peak > 4.0 * 50.0 * u.BAR + 200.0 * u.BAR  # the case such a bound gets wrong
    bound = float(
        st.from_log(st.clip_state(jnp.asarray(1e3), op), model.hydraulics.oil.vapour_floor)
    )
    assert peak < 0.5 * bound


def test_unconverged_point_is_flagged_not_nan(model):
    """Formulation 2 with c_q,max = 0.1 seals the trapped half-volumes so well that their
    pressure runs away past every bound (thousands of bar): the solve cannot converge, and the
    result says so with finite numbers, never a NaN flagged as good. The pump as machined:
    at the bushing micromotion its tips seal the tooth spaces on the bore (the run-in bore
    lets enough out for this point to converge)."""
    sets = ["leakage.flank.formulation=2", "leakage.flank.cq_max=0.1"]
    pump = load_pump("ref-8.2cc-new", sets)
    geometry = _geometry_with_bores_of(model, pump)
    m = eqx.tree_at(lambda m: m.hydraulics, model, hm.hydraulics(pump, geometry))
    res = sim.solve_hydraulics(m, _point(2000.0, 150.0))
    out = to_engineering(res)
    assert not bool(res.converged)
    assert out["converged"] is False
    assert out["result"] == st.RESULT_MESSAGES[int(res.solution.result)] != "converged"
    assert np.isfinite(out["residual_bar"]) and out["residual_bar"] > 1e-4


def test_absurd_operating_points_rejected_before_work():
    for kwargs, key in (
        ({"speed_rpm": 0.0, "p_delivery_bar": 100.0}, "speed_rpm"),
        ({"speed_rpm": 1e6, "p_delivery_bar": 100.0}, "speed_rpm"),
        ({"speed_rpm": 1000.0, "p_delivery_bar": float("nan")}, "p_delivery_bar"),
        (
            {"speed_rpm": 1000.0, "p_delivery_bar": 10.0, "temperature_degC": 400.0},
            "temperature_degC",
        ),
    ):
        with pytest.raises(PumpFileError) as e:
            sim.check_operating_point(**kwargs)
        assert e.value.key == key and key in str(e.value)


def test_simulate_command_rejects_bad_point_with_exit_2(capsys, tmp_path):
    code = cli.main(
        [
            "simulate",
            "ref-8.2cc",
            "--speed-rpm",
            "-5",
            "--pressure-bar",
            "100",
            "--plot",
            str(tmp_path / "f"),
        ]
    )
    assert code == 2
    assert "speed_rpm" in capsys.readouterr().err
    assert not (tmp_path / "f").exists()


# --- gradients ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "rel_step"),
    [
        ("ref-8.2cc-new", 0.02),
        # The run-in pump at the bushing micromotion (its tips off the worn wall, leaking four
        # times as much) bends within 0.5 % of h_lat: a 2 % step is 0.37 % off the tangent,
        # 0.1 % is 1e-4 off, 0.02 % 4e-6 (the differences converge to it).
        ("ref-8.2cc", 0.001),
    ],
)
def test_flow_gradient_through_the_periodic_solve_matches_finite_differences(
    model, reference_pumps, name, rel_step
):
    """d(flow)/d(h_lat) by forward mode through the steady state (its tangent from the implicit
    function theorem, not from unrolled Newton iterations) against central differences, on the
    pump as machined and on the default (run-in) one."""
    pump = reference_pumps[name]
    geometry = _geometry_with_bores_of(model, pump)
    h0 = float(pump.lateral_gap.height)
    op = _point(2000.0, 150.0)

    def flow_of(h):
        p2 = eqx.tree_at(lambda p: p.lateral_gap.height, pump, h)
        m2 = eqx.tree_at(lambda m: m.hydraulics, model, hm.hydraulics(p2, geometry))
        return sim.solve_hydraulics(m2, op).flow

    _, tangent = jax.jvp(flow_of, (jnp.asarray(h0),), (jnp.asarray(1.0),))
    d = rel_step * h0
    fd = (float(flow_of(jnp.asarray(h0 + d))) - float(flow_of(jnp.asarray(h0 - d)))) / (2.0 * d)
    assert float(tangent) < 0.0  # a wider gap leaks more
    assert abs(float(tangent) / fd - 1.0) < 2e-3

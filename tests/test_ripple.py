"""The pump as a ripple source (ISO 10767-1) and the ripple in a line.

One model of ref-8.2cc (tests/_shared.py) at 2000 rpm / 150 bar / 40 degC; the source
characteristics are computed once for three harmonics and shared.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from _shared import built_geometry

import gpjax_pump.solver as sim
from gpjax_pump import ripple as rp
from gpjax_pump import units as u
from gpjax_pump.hydraulics import ripple as hr
from gpjax_pump.hydraulics import steady as st
from gpjax_pump.line import LineFileError, load_line, parse_line
from gpjax_pump.line import elements as le

ORDERS = 3


@pytest.fixture(scope="module")
def model(reference_pumps):
    pump = reference_pumps["ref-8.2cc"]
    return sim.build_model(pump, geometry=built_geometry(pump))


@pytest.fixture(scope="module")
def point(model):
    op = sim.operating_point(2000.0, 150.0, 0.0, 40.0)
    res = sim.solve_hydraulics(model, op)
    hyd = model.hydraulics
    rho = hyd.oil.at(op.temperature).density(op.p_delivery)
    src = jax.jit(lambda h, o, p: hr.source_characteristics(h, o, model.options, p, ORDERS, rho))(
        hyd, op, res.solution.p0
    )
    return op, res, rho, src


def test_source_flow_is_the_fixed_pressure_delivered_flow(model, point):
    """Q_s is the delivered flow into the constant pressure: the steady result's Q_DP over a
    pitch (another code path, at the suction density) to 1e-9 of the mean."""
    op, res, rho, src = point
    steps = model.options.steps
    rho_s = model.hydraulics.oil.at(op.temperature).density(op.p_suction)
    q_result = np.asarray(res.delivered_flow)[:steps] * float(rho_s / rho)
    q = np.asarray(src.flow_samples)
    assert np.max(np.abs(q - q_result)) < 1e-9 * float(res.flow)
    # And its harmonics are those of that history's FFT.
    fft = np.fft.rfft(q_result) * 2 / steps
    phase = np.exp(-1j * 2 * np.pi * np.arange(1, ORDERS + 1) * 1 / steps)  # first sample at h
    np.testing.assert_allclose(np.asarray(src.source_flow), fft[1 : ORDERS + 1] * phase,
                               rtol=1e-9, atol=1e-12 * float(res.flow))  # fmt: skip


@pytest.fixture(scope="module")
def forced_columns(model, point):
    """The flow harmonics per unit port-pressure ripple by central differences of two forced
    periodic solves (nonlinear) for P_1 = +-eps and P_1 = +-i eps. The flow out of the port
    is taken from the pump's mass balance, m_D = m_S - d/dt sum(rho V), which holds exactly
    in the model, rather than from the port orifice's law, whose few-1e-4 lag behind the
    boundary the fixed step grid resolves only to about a percent."""
    op, res, rho, _ = point
    hyd, opts = model.hydraulics, model.options
    n = 2 * hyd.teeth + 2
    w = hyd.oil.vapour_floor
    oil = hyd.oil.at(op.temperature)
    phi = hr.sample_angles(opts, hyd.teeth)
    eps = 2e3

    @jax.jit
    def terms(c):
        _, samples, resid = hr.forced_orbit(hyd, op, opts, res.solution.p0, c)

        def one(ph, y):
            p = st.from_log(y[:n], w)
            stored = jnp.sum(oil.density(p) * hyd.node(ph).volume)
            return stored, hyd.flows(ph, p, op)["suction_port"][0]

        return jax.vmap(one)(jnp.asarray(phi), samples), resid

    omega = np.arange(1, ORDERS + 1) * hyd.teeth * float(op.speed)
    cols = []
    for j in (0, ORDERS):
        c = jnp.zeros(2 * ORDERS).at[j].set(eps)
        ((ma, sa), ra), ((mb, sb), rb) = terms(c), terms(-c)
        assert float(ra) < 1e-6 and float(rb) < 1e-6
        dm = hr.spectrum((sa - sb) / (2 * eps), phi, hyd.teeth, ORDERS)
        ds = hr.spectrum((ma - mb) / (2 * eps), phi, hyd.teeth, ORDERS)
        cols.append(np.asarray(dm - 1j * omega * ds) / float(rho))
    return cols


def test_harmonic_transfer_matches_forced_solves(point, forced_columns):
    """The linearised transfer (the augmented pitch's monodromies) against the finite
    differences: the direct term within 1 %, every term within 2 % of it."""
    _, _, _, src = point
    t = np.asarray(src.transfer)
    for col, j in zip(forced_columns, (0, ORDERS), strict=True):
        lin = t[:ORDERS, j] + 1j * t[ORDERS:, j]
        assert abs(lin[0] - col[0]) < 1e-2 * abs(col[0]), (lin, col)
        assert np.max(np.abs(lin - col)) < 2e-2 * abs(col[0]), (lin, col)
    y_fd = 0.5 * (forced_columns[0][0] - 1j * forced_columns[1][0])
    zs = complex(src.source_impedance[0])
    assert abs(zs - (-1.0 / y_fd)) < 1e-2 * abs(zs)


def test_source_impedance_is_the_delivery_side_compliance(model, point):
    """Z_s is capacitive (phase near -90 deg) and |Z_s| lies between 1 / (omega C) of the
    delivery volume alone and of it with every tooth space open to delivery."""
    op, _, _, src = point
    hyd = model.hydraulics
    k = hyd.oil.at(op.temperature).bulk_modulus(op.p_delivery)
    omega = np.arange(1, ORDERS + 1) * hyd.teeth * float(op.speed)
    vols = np.asarray(hyd.node(0.0).volume)
    upper = 1.0 / (omega * float(hyd.v_delivery / k))
    lower = 1.0 / (omega * float((hyd.v_delivery + vols[: 2 * hyd.teeth].sum()) / k))
    zs = np.asarray(src.source_impedance)
    assert np.all(np.abs(zs) < upper) and np.all(np.abs(zs) > lower)
    assert np.all(np.degrees(np.angle(zs)) < -75.0)


def test_zero_load_impedance_gives_the_source_flow(point):
    _, _, _, src = point
    p = rp.coupled_harmonics(src.transfer, jnp.zeros(ORDERS, complex), src.source_flow)
    assert np.max(np.abs(np.asarray(p))) == 0.0


OTHER = {
    "line": {"name": "other"},
    "sensor": [{"position_mm": 0.0}],
    "element": [
        {"type": "pipe", "length_mm": 2600.0, "inner_diameter_mm": 10.0},
        {"type": "valve", "cq": 0.6},
    ],
}


@pytest.mark.parametrize("line", ["thesis-bench", "other"])
def test_norton_model_predicts_the_coupled_solve(model, point, line):
    """From Q_s and Z_s alone, P = Q_s Z_s Z_L / (Z_s + Z_L) gives the coupled solve's harmonics
    (with the transfer's cross terms) within 3 % of the ripple's largest harmonic, and the
    first harmonic within 1 %, for two different lines. (The pump is periodic, not
    time-invariant: its transfer couples the harmonics by about 1 %, which on the weaker
    harmonics, fed by the first, reaches 5 % of their own amplitude.)"""
    op, res, rho, src = point
    ln = load_line(line) if line != "other" else parse_line(OTHER, source="other")
    fluid = rp.line_fluid(model.hydraulics.oil, op.temperature, op.p_delivery)
    q = float(res.flow)
    r_v = le.valve_resistance(float(op.p_delivery), q)
    omega = np.arange(1, ORDERS + 1) * 12 * float(op.speed)
    z_l = le.input_impedance(ln.elements, omega, fluid, q, r_v)
    full = np.asarray(rp.coupled_harmonics(src.transfer, z_l, src.source_flow))
    norton = np.asarray(rp.norton_ripple(src.source_flow, src.source_impedance, z_l))
    assert np.max(np.abs(norton - full)) < 3e-2 * np.max(np.abs(full))
    assert abs(norton[0] - full[0]) < 1e-2 * abs(full[0])


def test_unreachable_valve_is_rejected_before_any_work(model):
    thin = {
        "sensor": [{"position_mm": 0.0}],
        "element": [
            {"type": "pipe", "length_mm": 20000.0, "inner_diameter_mm": 2.0},
            {"type": "valve", "cq": 0.7},
        ],
    }
    line = parse_line(thin, source="thin.toml")
    op = sim.operating_point(3000.0, 20.0, 0.0, 40.0)
    with pytest.raises(LineFileError) as e:
        rp.check_reachable(model, op, line, 0.0)
    assert "thin.toml" in str(e.value) and "valve" in str(e.value) and "20" in str(e.value)


def test_ripple_point_end_to_end(model):
    """A ripple point on the shipped bench line: the mean at the sensor is the asked pressure,
    the valve area is Eq. 214's at the solved flow, the pump's steady state is exactly the plain
    solve's at the port's pressure (the line leaves it untouched), and the JSON values hold."""
    line = load_line("thesis-bench")
    op = sim.operating_point(2000.0, 150.0, 0.0, 40.0)
    # Eager: the coupled solve and the source characteristics are the compiled programs the
    # other tests use.
    r = rp.solve_ripple(model, op, line, ORDERS)
    assert int(r.result) == 0
    assert abs(float(r.mean_pressure) - 150e5) < 0.05 * u.BAR
    plain = sim.solve(model, sim.operating_point(2000.0, float(r.port_mean_pressure) / u.BAR))
    np.testing.assert_allclose(float(r.pump.flow), float(plain.flow), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(r.pump.hydraulic.solution.p0),
                               np.asarray(plain.hydraulic.solution.p0), rtol=1e-12)  # fmt: skip
    fluid = rp.line_fluid(model.hydraulics.oil, op.temperature, r.port_mean_pressure)
    drop = float(r.port_mean_pressure) - float(le.mean_drop(line.elements, r.mean_flow, fluid))
    want = float(r.mean_flow) / (0.7 * np.sqrt(2 * drop / float(fluid.density)))
    np.testing.assert_allclose(float(r.valve_area), want, rtol=1e-9)
    v = rp.ripple_to_engineering(r, 12, op.speed, line)
    for key in ("mean_pressure_bar", "ripple_peak_to_peak_bar", "valve_area_mm2", "harmonics",
                "source_flow_ripple", "source_impedance", "anechoic_ripple_rms_bar",
                "blocked_ripple_rms_bar", "converged", "result"):  # fmt: skip
        assert key in v
    assert len(v["harmonics"]) == ORDERS and v["converged"]
    _, _, p = rp.time_history(np.asarray(r.pressure), 12, op.speed)
    assert np.isclose(v["ripple_peak_to_peak_bar"], (p.max() - p.min()) / u.BAR)
    assert 0.0 < v["ripple_peak_to_peak_bar"] < 50.0
    assert v["blocked_ripple_rms_bar"] > v["anechoic_ripple_rms_bar"]


def test_cli_rejects_bad_options_before_work(tmp_path, capsys):
    from gpjax_pump.cli import main

    base = ["ripple", "ref-8.2cc", "--speed-rpm", "2000", "--pressure-bar", "150", "--json"]
    assert main(base + ["--harmonics", "0"]) == 2
    assert main(base + ["--sensor-mm", "99999"]) == 2
    bad = tmp_path / "bad.toml"
    bad.write_text('[[sensor]]\nposition_mm = 1.0\n[[element]]\ntype = "hose"\n')
    assert main(base + ["--line", str(bad)]) == 2
    out = capsys.readouterr().out
    assert "element[0].type" in out and "hose" in out


def test_measured_harmonics_separate_tooth_and_shaft_orders():
    """A synthetic record, 3.4 revolutions of a tooth ripple, a shaft-order component and
    noise-free mean: the FFT over the three whole revolutions returns each exactly."""
    z, speed = 12, 2000 * 2 * np.pi / 60
    t = np.arange(0.0, 3.4 * 2 * np.pi / speed, 1.0 / 51_200)
    phi = speed * t
    p = 150e5 + 2e5 * np.cos(z * phi + 0.3) + 0.5e5 * np.cos(2 * z * phi - 1.0)
    p = p + 0.3e5 * np.cos(phi + 0.7)
    m = rp.measured_harmonics(t, p, speed, z, orders=3)
    assert m.revolutions == 3
    np.testing.assert_allclose(np.asarray(m.tooth), [2e5 * np.exp(0.3j), 0.5e5 * np.exp(-1j), 0],
                               atol=10.0)  # fmt: skip
    np.testing.assert_allclose(complex(m.shaft[0]), 0.3e5 * np.exp(0.7j), atol=10.0)
    assert np.max(np.abs(np.asarray(m.shaft[1:]))) < 10.0
    with pytest.raises(ValueError, match="revolutions"):
        rp.measured_harmonics(t[:100], p[:100], speed, z)


def test_synthetic_ripple_file_round_trip(tmp_path):
    """A synthetic record written as a ripple CSV loads back, and its FFT over whole
    revolutions returns the model's harmonics and the added shaft order within the noise."""
    from types import SimpleNamespace

    from gpjax_pump.bench import load_ripple_csv
    from gpjax_pump.bench.ripple_synth import synthetic_record, write_synthetic_ripple

    harmonics = np.array([1.2e5 * np.exp(0.4j), 0.3e5 * np.exp(-2.0j), 0.05e5 * np.exp(1j)])
    res = SimpleNamespace(pressure=harmonics, mean_pressure=150e5)
    speed = 1500 * 2 * np.pi / 60
    rec = synthetic_record(res, 12, speed, revolutions=6, seed=3)
    op = {"speed_rpm": 1500.0, "p_suction_bar": 0.0, "p_delivery_bar": 150.0, "T_oil_degC": 40.0}
    data = write_synthetic_ripple(tmp_path / "r.csv", rec, op, {"position_mm": 400.0})
    back = load_ripple_csv(tmp_path / "r.csv")
    assert back.time.shape == data.time.shape
    m = rp.measured_harmonics(back.time, back.p_delivery, back.speed, 12, orders=3)
    # The noise's share of a bin: sigma sqrt(2 / N) (about 0.001 bar here).
    tol = 5 * rec.noise * np.sqrt(2.0 / (m.revolutions * 2048))
    np.testing.assert_allclose(np.asarray(m.tooth), harmonics, atol=tol + 1e-6 * 1.2e5)
    assert abs(abs(complex(m.shaft[0])) - rec.shaft_amplitude) < tol + 100.0

"""The delivery line alone against closed forms, and its files' validation."""

import numpy as np
import pytest
import scipy.special as sp

from gpjax_pump.line import LineFileError, load_line, parse_line
from gpjax_pump.line import elements as le
from gpjax_pump.line.bessel import friction_ratio

RHO, K, MU = 870.0, 1.6e9, 0.04
FLUID = le.Fluid(RHO, K, MU)
C = np.sqrt(K / RHO)


def pipe(length=2.0, diameter=0.012, friction="none", modulus=0.0):
    return le.Pipe(length, diameter, modulus, friction)


def extrema(f, z, kind):
    """Frequencies of the local minima (or maxima) of |z| on the grid f."""
    a = np.abs(np.asarray(z))
    inner = a[1:-1]
    mask = (
        (inner < a[:-2]) & (inner < a[2:]) if kind == "min" else (inner > a[:-2]) & (inner > a[2:])
    )
    return f[1:-1][mask]


@pytest.mark.parametrize("end", ["closed", "open"])
@pytest.mark.parametrize("modulus", [0.0, 7e8])
def test_lossless_pipe_resonances(end, modulus):
    """Closed end: |Z_in| minima at odd multiples of c/4L, maxima at multiples of c/2L; an
    open end the other way round (within 0.5 %); a hose's modulus sets c."""
    p = pipe(modulus=modulus)
    c = np.sqrt((modulus or K) / RHO)
    f = np.linspace(20.0, 2.2 * c / (2 * p.length), 40001)
    r_end = 1e30 if end == "closed" else 1e-30
    z = le.input_impedance((p,), 2 * np.pi * f, FLUID, 1e-4, r_end)
    quarter, half = c / (4 * p.length), c / (2 * p.length)
    lows = extrema(f, z, "min")
    highs = extrema(f, z, "max")
    want_low = quarter * np.array([1, 3]) if end == "closed" else half * np.array([1, 2])
    want_high = half * np.array([1, 2]) if end == "closed" else quarter * np.array([1, 3])
    np.testing.assert_allclose(lows[:2], want_low, rtol=5e-3)
    np.testing.assert_allclose(highs[:2], want_high, rtol=5e-3)


def bessel_reference(p, omega, r_end):
    """Input impedance of the dissipative laminar line with scipy's Bessel functions."""
    a = np.pi * p.diameter**2 / 4
    kappa = p.diameter / 2 * np.sqrt(-1j * omega * RHO / MU)
    g = 2 * sp.jve(1, kappa) / (kappa * sp.jve(0, kappa))
    z = 1j * omega * RHO / a / (1 - g)
    y = 1j * omega * a / K
    gam = np.sqrt(z * y)
    zc = z / gam
    t = np.tanh(gam * p.length)
    return zc * (r_end + zc * t) / (zc + r_end * t)


@pytest.mark.parametrize("rpm", [1000.0, 3000.0])
@pytest.mark.parametrize("r_end", [1e11, 1e8])
def test_laminar_line_matches_bessel_solution(rpm, r_end):
    """Within 1 % up to the 10th pumping harmonic of a 12-tooth pump."""
    p = pipe(friction="laminar")
    omega = 2 * np.pi * np.arange(1, 11) * 12 * rpm / 60
    got = np.asarray(le.input_impedance((p,), omega, FLUID, 1e-4, r_end))
    ref = bessel_reference(p, omega, r_end)
    np.testing.assert_allclose(got, ref, rtol=1e-2)


def test_friction_ratio_against_scipy():
    """Series and asymptotic branches against scipy's (exponentially scaled) Bessel functions,
    across the switch at |kappa| = 12."""
    r = np.concatenate([np.logspace(-2, 1, 30), np.linspace(11, 13, 21), np.logspace(1.2, 3, 30)])
    kappa = r * np.exp(-0.25j * np.pi)
    ref = 2 * sp.jve(1, kappa) / (kappa * sp.jve(0, kappa))
    assert np.all(np.isfinite(ref))
    np.testing.assert_allclose(np.asarray(friction_ratio(kappa)), ref, rtol=1e-6)


def test_laminar_low_frequency_limit():
    """As omega -> 0 the laminar model tends to Poiseuille's resistance and 4/3 of the
    plug-flow inertance."""
    p = pipe(friction="laminar")
    omega = 2 * np.pi * 0.01
    z = complex(le.series_impedance(p, omega, FLUID))
    a = p.area
    np.testing.assert_allclose(z.real, 8 * np.pi * MU / a**2, rtol=1e-3)
    np.testing.assert_allclose(z.imag, 4 / 3 * omega * RHO / a, rtol=1e-3)


def test_volume_matches_short_blocked_pipe():
    p = pipe(length=0.05, diameter=0.03)
    omega = 2 * np.pi * np.array([50.0, 200.0])
    zp = np.asarray(le.input_impedance((p,), omega, FLUID, 1e-4, 1e30))
    zv = np.asarray(le.input_impedance((le.Volume(p.area * p.length),), omega, FLUID, 1e-4, 1e30))
    np.testing.assert_allclose(zp, zv, rtol=1e-3)


@pytest.mark.parametrize("friction", ["none", "steady", "laminar"])
def test_cascade_of_halves_is_the_whole(friction):
    omega = 2 * np.pi * np.array([100.0, 1234.0, 5000.0])
    whole = le.chain_matrix((pipe(friction=friction),), omega, FLUID, 1e-4)
    half = pipe(length=1.0, friction=friction)
    halves = le.chain_matrix((half, half), omega, FLUID, 1e-4)
    np.testing.assert_allclose(np.asarray(halves), np.asarray(whole), rtol=1e-9, atol=1e-9)


def test_wave_speed():
    np.testing.assert_allclose(float(le.wave_speed(pipe(), FLUID)), C, rtol=1e-12)
    hose = pipe(modulus=5e8)
    np.testing.assert_allclose(float(le.wave_speed(hose, FLUID)), np.sqrt(5e8 / RHO), rtol=1e-12)


def test_orifice_and_valve_laws():
    q, dp, cq = 2.5e-4, 150e5, 0.7
    area = float(le.valve_area(dp, q, cq, RHO))
    np.testing.assert_allclose(area, q / (0.7 * np.sqrt(2 * dp / RHO)), rtol=1e-12)  # Eq. 214
    np.testing.assert_allclose(float(le.valve_drop(area, q, cq, RHO)), dp, rtol=1e-12)
    orifice = le.Orifice(1e-5, 0.7)
    t = np.asarray(le.element_matrix(orifice, 100.0, FLUID, q))
    drop = lambda qq: float(le.mean_drop((orifice,), qq, FLUID))  # noqa: E731
    np.testing.assert_allclose(t[0, 1].real, (drop(q * 1.0001) - drop(q * 0.9999)) / (2e-4 * q),
                               rtol=1e-6)  # fmt: skip


def test_shipped_line_and_sensor_split():
    line = load_line("thesis-bench")
    assert line.sensors[0] > 0.0 and line.valve.area == 0.0
    total = line.length
    for x in (0.0, line.sensors[0], 0.7 * total, total):
        up, down = le.upstream(line, x), le.downstream(line, x)
        length = sum(e.length for e in up + down if isinstance(e, le.Pipe))
        assert abs(length - total) < 1e-12
        omega = 2 * np.pi * np.array([400.0, 2400.0])
        whole = np.asarray(le.chain_matrix(line.elements, omega, FLUID, 2e-4))
        split = np.asarray(
            le.chain_matrix(up, omega, FLUID, 2e-4) @ le.chain_matrix(down, omega, FLUID, 2e-4)
        )
        np.testing.assert_allclose(split, whole, rtol=1e-9, atol=1e-6)


GOOD = {
    "line": {"name": "t"},
    "sensor": [{"name": "s", "position_mm": 100.0}],
    "element": [
        {"type": "pipe", "length_mm": 500.0, "inner_diameter_mm": 12.0},
        {"type": "volume", "volume_cc": 10.0},
        {"type": "orifice", "diameter_mm": 6.0, "cq": 0.7},
        {"type": "valve", "cq": 0.7},
    ],
}


def variant(path, value):
    import copy

    d = copy.deepcopy(GOOD)
    target = d
    for k in path[:-1]:
        target = target[k]
    if value is KeyError:
        del target[path[-1]]
    else:
        target[path[-1]] = value
    return d


BAD = [
    (("element", 0, "length_mm"), -1.0, "element[0].length_mm"),
    (("element", 0, "inner_diameter_mm"), 0.0, "element[0].inner_diameter_mm"),
    (("element", 1, "type"), "bellows", "element[1].type"),
    (("sensor", 0, "position_mm"), 900.0, "sensor[0].position_mm"),
    (("sensor", 0, "position_mm"), -5.0, "sensor[0].position_mm"),
    (("element", 2, "cq"), 1.5, "element[2].cq"),
    (("element", 0, "friction"), "turbulent", "element[0].friction"),
    (("element", 0, "colour"), "red", "element[0].colour"),
    (("element", 1, "volume_cc"), "ten", "element[1].volume_cc"),
    (("element", 0, "length_mm"), KeyError, "element[0].length_mm"),
    (("element", 3, "type"), "orifice", "element[3].type"),
    (("pump",), {}, "pump"),
    (("element", 2, "area_mm2"), 20.0, "element[2].area_mm2"),
    (("element", 0, "bulk_modulus_bar"), 0.0, "element[0].bulk_modulus_bar"),
]


def test_good_line_parses():
    line = parse_line(GOOD, source="good.toml")
    assert len(line.elements) == 3 and line.sensors == (0.1,)


@pytest.mark.parametrize(("path", "value", "key"), BAD, ids=[b[2] + str(b[1]) for b in BAD])
def test_bad_line_rejected_naming_key_and_value(path, value, key):
    with pytest.raises(LineFileError) as e:
        parse_line(variant(path, value), source="bad.toml")
    keys = [p.key for p in e.value.problems]
    assert key in keys, (keys, str(e.value))
    text = str(e.value)
    assert "bad.toml" in text and key in text
    if value is not KeyError and not isinstance(value, dict):
        assert repr(value) in text or str(value) in text


def test_missing_line_file():
    with pytest.raises(LineFileError, match="not found"):
        load_line("/nonexistent/line.toml")

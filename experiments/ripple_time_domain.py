"""The ripple solve against a brute time-domain reference: the pump and a finely lumped line
integrated together from rest with diffrax (:mod:`gpjax_pump.line.lumped`) until periodic.

Compares the first five harmonics at the sensor (amplitude and phase) at 1000 rpm / 50 bar and
3000 rpm / 250 bar (40 degC) on ref-8.2cc, with a line of steady-friction pipes (the friction
model a lumped line reproduces), and reports how periodic the reference has become (its last
two revolutions' harmonics). Writes one file per point and their summary.json into
experiments/results/ripple_time_domain/. Minutes per point (about 190 000 steps for three
revolutions at 1000 rpm).

    .venv/bin/python experiments/ripple_time_domain.py [--revolutions 3] [--dx-mm 20] \
        [--points 1000:50,3000:250]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax
import numpy as np

import gpjax_pump as gp
from gpjax_pump import coupling as cp
from gpjax_pump.cache import cache_dir
from gpjax_pump.geometry.store import load_or_build
from gpjax_pump.hydraulics.model import hydraulics
from gpjax_pump.line import lumped, parse_line
from gpjax_pump.ripple import line_fluid, solve_ripple

LINE = {
    "line": {"name": "time-domain test line (ours)"},
    "sensor": [{"name": "junction", "position_mm": 400.0}],
    "element": [
        {"type": "pipe", "length_mm": 400.0, "inner_diameter_mm": 12.0, "friction": "steady"},
        {"type": "volume", "volume_cc": 10.0},
        {"type": "pipe", "length_mm": 600.0, "inner_diameter_mm": 10.0, "friction": "steady"},
        {"type": "valve", "cq": 0.7},
    ],
}
OUT = Path(__file__).parent / "results" / "ripple_time_domain"


def compare(model, speed, pressure, revolutions, dx, rtol, orders=5):
    line = parse_line(LINE, source="experiment")
    op = gp.operating_point(speed, pressure, 0.0, 40.0)
    t0 = time.perf_counter()
    res = jax.jit(lambda m, o: solve_ripple(m, o, line, 10))(model, op)
    t_freq = time.perf_counter() - t0
    pump = model.pump
    hyd = hydraulics(pump, model.geometry, cp.micromotion(pump, res.pump.eccentricity))
    op_port = gp.operating_point(speed, float(res.port_mean_pressure) / 1e5, 0.0, 40.0)
    fluid = line_fluid(hyd.oil, op.temperature, res.port_mean_pressure)
    lad = lumped.ladder(line, fluid, float(res.valve_area), dx)
    t0 = time.perf_counter()
    ts, p, code, steps = lumped.integrate(
        hyd, op_port, res.pump.hydraulic.solution.p0, lad, fluid, float(res.mean_flow),
        revolutions, rtol=rtol,
    )  # fmt: skip
    t_time = time.perf_counter() - t0
    node = int(np.argmin(np.abs(lad.position - line.sensors[0])))
    z = pump.gears.teeth
    p = np.asarray(p)[:, node]
    half = p.shape[0] // 2
    ref = lumped.harmonics(p[half:], z, orders)
    prev = lumped.harmonics(p[:half], z, orders)
    got = np.asarray(res.pressure)[:orders]
    norton = np.asarray(res.norton_pressure)[:orders]
    return {
        "speed_rpm": speed,
        "pressure_bar": pressure,
        "diffrax_result": str(code),
        "diffrax_steps": int(steps),
        "rtol": rtol,
        "revolutions": revolutions,
        "segment_mm": dx * 1e3,
        "nodes": int(lad.compliance.shape[0]),
        "frequency_seconds": t_freq,
        "time_domain_seconds": t_time,
        "amplitude_bar": {"frequency_domain": (np.abs(got) / 1e5).tolist(),
                          "time_domain": (np.abs(ref) / 1e5).tolist()},
        "amplitude_rel_diff": (np.abs(got) / np.abs(ref) - 1.0).tolist(),
        "phase_diff_deg": np.degrees(np.angle(got / ref)).tolist(),
        "norton_amplitude_rel_diff": (np.abs(norton) / np.abs(ref) - 1.0).tolist(),
        "norton_phase_diff_deg": np.degrees(np.angle(norton / ref)).tolist(),
        "periodicity_rel": (np.abs(ref - prev) / np.abs(ref)).tolist(),
        "mean_pressure_bar": float(np.mean(p[half:])) / 1e5,
        "mean_pressure_frequency_domain_bar": float(res.mean_pressure) / 1e5,
    }  # fmt: skip


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--revolutions", type=int, default=3)
    ap.add_argument("--dx-mm", type=float, default=20.0)
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--points", default="1000:50,3000:250", help="rpm:bar,...")
    ap.add_argument("--pump", default="ref-8.2cc")
    args = ap.parse_args()
    pump = gp.load_pump(args.pump)
    geo, _ = load_or_build(pump, cache_dir() / "geometry")
    model = gp.build_model(pump, geometry=geo, displacement_basis="eq102")
    points = [tuple(float(v) for v in x.split(":")) for x in args.points.split(",")]
    rows = []
    for s, p in points:
        rows.append(compare(model, s, p, args.revolutions, args.dx_mm * 1e-3, args.rtol))
        print(json.dumps(rows[-1]), flush=True)
    OUT.mkdir(parents=True, exist_ok=True)
    for r in rows:
        name = f"point_{r['speed_rpm']:g}rpm_{r['pressure_bar']:g}bar.json"
        (OUT / name).write_text(json.dumps(r, indent=1) + "\n")
    # The summary gathers every point run so far (each run may do some of them).
    every = [json.loads(f.read_text()) for f in sorted(OUT.glob("point_*.json"))]
    (OUT / "summary.json").write_text(json.dumps(every, indent=1) + "\n")
    print(json.dumps(rows))


if __name__ == "__main__":
    main()

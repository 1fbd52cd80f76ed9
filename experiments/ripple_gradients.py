"""Gradients of the first harmonic's amplitude at the sensor against finite differences.

d|P_1| / d theta for the flank's c_q,max and lambda_crit and the delivery groove's depth, by
forward-mode autodiff through :func:`gpjax_pump.ripple.solve_ripple` (the coupled solve's
implicit tangent, the augmented pitch, the line) and by central differences of two solves
(relative step --step). A step of 1e-3 moves the first harmonic by 1.5e-6 of itself through
the groove depth, which the differences resolve, but by only 1e-7 through either flank
coefficient, below what the solves' default tolerance resolves (at a step of 3e-2 the
differences still miss, and the groove's picks up curvature; both runs' results are kept).
ref-8.2cc, 2000 rpm / 150 bar / 40 degC, the shipped bench line. Writes
experiments/results/ripple_gradients/summary_step<STEP>.json.

    .venv/bin/python experiments/ripple_gradients.py [--step 1e-3] [--harmonics 5]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp

import gpjax_pump as gp
from gpjax_pump.cache import cache_dir, enable_compilation_cache
from gpjax_pump.geometry.store import load_or_build
from gpjax_pump.line import load_line
from gpjax_pump.ripple import solve_ripple

OUT = Path(__file__).parent / "results" / "ripple_gradients"
PARAMS = {
    "leakage.flank.cq_max": lambda p: p.leakage.flank.cq_max,
    "leakage.flank.lambda_crit": lambda p: p.leakage.flank.lambda_crit,
    "grooves.delivery.depth": lambda p: p.grooves.delivery.depth,
}


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--step", type=float, default=1e-3)
    ap.add_argument("--harmonics", type=int, default=5)
    args = ap.parse_args()
    enable_compilation_cache()
    pump = gp.load_pump("ref-8.2cc")
    geo, _ = load_or_build(pump, cache_dir() / "geometry")
    model = gp.build_model(pump, geometry=geo, displacement_basis="eq102")
    line = load_line("thesis-bench")
    op = gp.operating_point(2000.0, 150.0, 0.0, 40.0)

    wheres = tuple(PARAMS.values())
    x0 = jnp.stack([w(model.pump) for w in wheres])

    def amp(x):
        m = eqx.tree_at(lambda mm: tuple(w(mm.pump) for w in wheres), model, tuple(x))
        return jnp.abs(solve_ripple(m, op, line, args.harmonics).pressure[0])

    f = jax.jit(amp)
    jvp = jax.jit(lambda x, t: jax.jvp(amp, (x,), (t,)))
    rows = {}
    for i, name in enumerate(PARAMS):
        e = jnp.zeros(3).at[i].set(1.0)
        value, tangent = jvp(x0, e)
        h = args.step * float(x0[i])
        fd = (f(x0 + h * e) - f(x0 - h * e)) / (2 * h)
        rows[name] = {
            "value": float(x0[i]),
            "amplitude_bar": float(value) / 1e5,
            "autodiff_bar_per_unit": float(tangent) / 1e5,
            "finite_difference_bar_per_unit": float(fd) / 1e5,
            "relative_difference": float(tangent / fd - 1.0),
        }
        print(name, rows[name], flush=True)
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / f"summary_step{args.step:g}.json").write_text(json.dumps(rows, indent=1) + "\n")
    print(json.dumps(rows))


if __name__ == "__main__":
    main()

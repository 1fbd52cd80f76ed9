"""How much ripple data sharpens the flank coefficients: Gauss-Newton 1-sigma of the flank's
c_q,max and lambda_crit, and their correlation, from flow and torque alone and with the first k
ripple harmonic amplitudes added, at the thesis's ripple points (1000/2000/3500 rpm x
50/150/250 bar, 40 degC) on ref-8.2cc with the shipped bench line.

The covariance at the truth is (J^T W J)^-1 with J the Jacobian of the residuals (model minus
data, each over its sigma) in the two parameters, by forward-mode autodiff through
:func:`gpjax_pump.ripple.solve_ripple`. Sigmas: the thesis bench's flow 0.75 L/min and torque
0.5 N m (Table 16, one sigma); for a ripple amplitude [ours] 3 % of it plus 0.01 bar (a
dynamic transducer's calibration and the line model's own error, which dominate its noise).
Writes experiments/results/ripple_identifiability/summary.json.

    .venv/bin/python experiments/ripple_identifiability.py [--harmonics 5]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import gpjax_pump as gp
from gpjax_pump.cache import cache_dir, enable_compilation_cache
from gpjax_pump.geometry.store import load_or_build
from gpjax_pump.line import load_line
from gpjax_pump.ripple import solve_ripple

OUT = Path(__file__).parent / "results" / "ripple_identifiability"
SPEEDS = (1000.0, 2000.0, 3500.0)
PRESSURES = (50.0, 150.0, 250.0)
SIGMA_FLOW = 0.75 / 60e3
SIGMA_TORQUE = 0.5
RIPPLE_REL, RIPPLE_ABS = 0.03, 0.01e5


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--harmonics", type=int, default=5)
    args = ap.parse_args()
    enable_compilation_cache()
    k = args.harmonics
    pump = gp.load_pump("ref-8.2cc")
    geo, _ = load_or_build(pump, cache_dir() / "geometry")
    model = gp.build_model(pump, geometry=geo, displacement_basis="eq102")
    line = load_line("thesis-bench")
    x0 = jnp.stack([model.pump.leakage.flank.cq_max, model.pump.leakage.flank.lambda_crit])

    def outputs(x, op):
        m = eqx.tree_at(
            lambda mm: (mm.pump.leakage.flank.cq_max, mm.pump.leakage.flank.lambda_crit),
            model,
            (x[0], x[1]),
        )
        r = solve_ripple(m, op, line, k)
        return jnp.concatenate([jnp.stack([r.pump.flow, r.pump.torque]), jnp.abs(r.pressure)])

    @jax.jit
    def jac(op):
        y, j0 = jax.jvp(lambda x: outputs(x, op), (x0,), (jnp.array([1.0, 0.0]),))
        _, j1 = jax.jvp(lambda x: outputs(x, op), (x0,), (jnp.array([0.0, 1.0]),))
        return y, jnp.stack([j0, j1], axis=1)

    rows, blocks = [], []
    t0 = time.perf_counter()
    for n in SPEEDS:
        for p in PRESSURES:
            y, j = jac(gp.operating_point(n, p, 0.0, 40.0))
            y, j = np.asarray(y), np.asarray(j)
            sig = np.concatenate([[SIGMA_FLOW, SIGMA_TORQUE], RIPPLE_REL * y[2:] + RIPPLE_ABS])
            blocks.append(j / sig[:, None])
            rows.append(
                {"speed_rpm": n, "pressure_bar": p, "amplitudes_bar": (y[2:] / 1e5).tolist()}
            )
            print(rows[-1], flush=True)
    scaled = np.concatenate([b[None] for b in blocks])  # (points, outputs, 2)

    def summary(sel):
        jj = scaled[:, sel, :].reshape(-1, 2)
        cov = np.linalg.inv(jj.T @ jj)
        sd = np.sqrt(np.diag(cov))
        return {
            "sigma_cq_max": sd[0],
            "sigma_lambda_crit": sd[1],
            "sigma_cq_max_rel": sd[0] / float(x0[0]),
            "sigma_lambda_crit_rel": sd[1] / float(x0[1]),
            "correlation": cov[0, 1] / (sd[0] * sd[1]),
        }

    out = {
        "truth": {"cq_max": float(x0[0]), "lambda_crit": float(x0[1])},
        "flow_torque": summary([0, 1]),
        "flow_torque_ripple": summary(list(range(2 + k))),
        "ripple_only": summary(list(range(2, 2 + k))),
        "harmonics": k,
        "seconds": time.perf_counter() - t0,
        "points": rows,
    }
    OUT.mkdir(parents=True, exist_ok=True)
    (OUT / "summary.json").write_text(json.dumps(out, indent=1, default=float) + "\n")
    print(json.dumps(out, default=float))


if __name__ == "__main__":
    main()

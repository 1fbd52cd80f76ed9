"""Design gradients through the geometry tables and the coupled solve, against central
finite differences.

    .venv/bin/python experiments/design_gradients.py [--point 2000/150/40] [--rel-step 3e-4]

On ref-8.2cc at one operating point, the forward-mode derivatives (one program, a tangent per
key, :class:`gpjax_pump.design.DesignProblem`) of the mean flow, the torque and the smooth peak
trapped pressure with respect to each tooth, tool and groove key are compared with central
differences of the same evaluation (x -+ h, h = rel-step x). The check asked for: within 1 %,
or 1e-3 of the quantity's scale (its value per unit relative change of the key, |f| / |x|).
Writes ``design_gradients.json`` under ``experiments/results/design_gradients/``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from gpjax_pump.cache import enable_compilation_cache
from gpjax_pump.design import DesignProblem, variables_for
from gpjax_pump.hydraulics.model import operating_point
from gpjax_pump.pump.loader import load_pump

KEYS = (
    "gears.profile_shift",
    "tool.tip_radius_coeff",
    "tool.addendum_coeff",
    "tool.dedendum_coeff",
    "gears.pressure_angle_deg",
    "grooves.delivery.distance_mm",
    "grooves.delivery.width_mm",
    "grooves.delivery.depth_mm",
    "grooves.suction.distance_mm",
    "grooves.suction.width_mm",
    "grooves.suction.depth_mm",
)
ROWS = ("flow_lpm", "torque_Nm", "peak_trapped_pressure")
RESULTS = Path(__file__).resolve().parent / "results" / "design_gradients"


def say(s):
    print(s, file=sys.stderr, flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--point", default="2000/150/40")
    ap.add_argument("--rel-step", type=float, default=3e-4)
    ap.add_argument("--keys", default=",".join(KEYS))
    ap.add_argument("--out", default=str(RESULTS))
    args = ap.parse_args(argv)
    enable_compilation_cache()
    n, p, t = (float(v) for v in args.point.split("/"))
    pump = load_pump("ref-8.2cc")
    keys = args.keys.split(",")
    # Bounds only set the logistic transform here; +-10 % keeps every corner a valid gear.
    bounds = {}
    for k in keys:
        from gpjax_pump.pump.model import get_value

        x0 = float(get_value(pump, k))
        bounds[k] = (0.9 * x0, 1.1 * x0)
    variables = variables_for(pump, keys, bounds)
    op = operating_point(np.array([n]), np.array([p]), 0.0, np.array([t]))
    t0 = time.perf_counter()
    prob = DesignProblem(pump, variables, ["peak_trapped_pressure"], op, progress=say)
    x0 = np.array([v.initial for v in variables])
    u0 = prob.u_of(x0)
    say(f"{len(keys)} keys: the gradient program compiles (minutes)")
    ev = prob.evaluate(u0)
    t_grad = time.perf_counter() - t0
    say(f"gradient in {t_grad:.0f} s (with compilation)")
    t1 = time.perf_counter()
    ev2 = prob.evaluate(u0)
    t_grad2 = time.perf_counter() - t1
    assert np.allclose(ev2.jac, ev.jac)

    def rows_of(e):
        return {
            "flow_lpm": e.outputs["flow_lpm"],
            "torque_Nm": e.outputs["torque_Nm"],
            "peak_trapped_pressure": e.objectives["peak_trapped_pressure"],
        }

    base = rows_of(ev)
    out = {}
    worst = 0.0
    for j, v in enumerate(variables):
        h = args.rel_step * abs(v.initial)
        vals = []
        for sgn in (+1, -1):
            x = x0.copy()
            x[j] += sgn * h
            e = prob.evaluate(prob.u_of(x), gradient=False)
            if not e.converged:
                say(f"{v.key}: the solve at x {'+-'[sgn < 0]} h did not converge")
            vals.append(rows_of(e))
        entry = {}
        for r in ROWS:
            ad = float(ev.gradient(prob, r)[j])
            fd = (vals[0][r] - vals[1][r]) / (2 * h)
            scale = abs(base[r]) / abs(v.initial)
            err = abs(ad - fd)
            ok = err <= 0.01 * abs(fd) or err <= 1e-3 * scale
            rel = err / max(abs(fd), 1e-300)
            entry[r] = {"forward": ad, "central_fd": fd, "rel_err": rel, "scale": scale, "ok": ok}
            if not ok:
                worst = max(worst, rel)
        out[v.key] = entry
        say(
            f"{v.key:32s} "
            + "  ".join(
                f"{r}: {entry[r]['forward']:+.5g} vs {entry[r]['central_fd']:+.5g} "
                f"({'ok' if entry[r]['ok'] else 'FAIL'})"
                for r in ROWS
            )
        )
    record = {
        "pump": "ref-8.2cc",
        "point": args.point,
        "rel_step": args.rel_step,
        "keys": keys,
        "values": base,
        "gradients": out,
        "all_ok": all(e[r]["ok"] for e in out.values() for r in ROWS),
        "seconds_first_gradient": t_grad,
        "seconds_gradient": t_grad2,
        "seconds_total": time.perf_counter() - t0,
    }
    folder = Path(args.out)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "design_gradients.json").write_text(json.dumps(record, indent=2) + "\n")
    say(f"all within tolerance: {record['all_ok']}; wrote {folder / 'design_gradients.json'}")
    return 0 if record["all_ok"] else 1


if __name__ == "__main__":
    sys.exit(main())

"""What a design study reports: its summary (JSON), the before/after table and the scans."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .. import units as u

if TYPE_CHECKING:
    from .optimise import DesignResult


def _means(ev, names) -> dict:
    return {n: float(np.mean(ev.report["objectives"][n])) for n in names}


def summary(res: DesignResult) -> dict:
    """The study as plain data: variables, objectives (true means, and the smooth ones the
    optimiser saw), constraints, iterations, convergence and time."""
    p = res.problem
    ini, opt = res.initial, res.optimum
    variables = {
        v.key: {
            "initial": v.initial,
            "optimum": float(x),
            "unit": v.unit,
            "lower": v.lower,
            "upper": v.upper,
        }
        for v, x in zip(p.variables, opt.x, strict=True)
    }
    objectives = {
        n: {
            "initial": _means(ini, [n])[n],
            "optimum": _means(opt, [n])[n],
            "smooth_initial": ini.objectives[n],
            "smooth_optimum": opt.objectives[n],
            "weight": res.weights.get(n, 0.0),
        }
        for n in p.objectives
    }
    return {
        "variables": variables,
        "objective_initial": res.objective_initial,
        "objective_optimum": res.objective_optimum,
        "objectives": objectives,
        "constraints": res.constraint_table(),
        "constraints_initial": res.constraint_table(ini),
        "iterations": res.iterations,
        "evaluations": res.history[-1]["evaluations"] if res.history else 0,
        "converged": res.converged,
        "message": res.message,
        "seconds": res.seconds,
        "width_mm": {
            "initial": float(ini.report["width"]) / u.MM,
            "optimum": float(opt.report["width"]) / u.MM,
        },
        "all_points_converged": bool(opt.converged),
    }


def point_rows(res: DesignResult) -> list[dict]:
    """Before and after at every operating point (engineering units)."""
    op = res.problem.op
    rows = []
    for i in range(np.shape(op.speed)[0]):
        row = {
            "speed_rpm": float(op.speed[i]) / u.RPM,
            "p_delivery_bar": float(op.p_delivery[i]) / u.BAR,
            "T_oil_degC": float(op.temperature[i]) - u.KELVIN,
        }
        for tag, ev in (("before", res.initial), ("after", res.optimum)):
            r = ev.report
            row[f"flow_lpm_{tag}"] = float(r["flow"][i]) / u.LPM
            row[f"torque_Nm_{tag}"] = float(r["torque"][i])
            row[f"eta_vol_{tag}"] = float(r["volumetric_efficiency"][i])
            row[f"eta_hm_{tag}"] = float(r["hydromechanical_efficiency"][i])
            row[f"p_chamber_max_bar_{tag}"] = float(r["chamber_pressure_max"][i]) / u.BAR
            row[f"p_chamber_min_bar_{tag}"] = float(r["chamber_pressure_min"][i]) / u.BAR
            for n in res.problem.objectives:
                row[f"{n}_{tag}"] = float(r["objectives"][n][i])
        rows.append(row)
    return rows


def scan(res: DesignResult, k: int, progress=None) -> dict:
    """The weighted objective along each variable through the optimum, the others held:
    key -> (x values in file units, objective). ``k`` points spread over the bounds (the optimum
    itself among them); a point whose solve fails is NaN."""
    from .optimise import _Merit

    p = res.problem
    merit = _Merit(p, res.weights, res.constraints, res.initial)
    out = {}
    for j, v in enumerate(p.variables):
        xs = np.linspace(v.lower, v.upper, k + 2)[1:-1]
        xs = np.sort(np.append(xs, res.optimum.x[j]))
        fs = []
        for x in xs:
            xv = np.array(res.optimum.x, dtype=float)
            xv[j] = x
            ev = p.evaluate(p.u_of(xv))
            fs.append(merit.objective(ev)[0] if ev.converged else np.nan)
        if progress:
            progress(f"scanned {v.key} at {len(xs)} values")
        out[v.key] = (xs, np.array(fs))
    return out

"""B1 and B5 of the performance guide: one operating point to its periodic steady state.

    .venv/bin/python benchmarks/steady_state.py [--quick]

In one process, for ref-8.2cc at a few operating points:

- **ours**: ``gpjax_pump.solver.solve_hydraulics`` (Newton shooting on the pitch map with our
  fixed-grid Radau IIA, plus the pitch of samples that gives the flow, the gears held at the
  bushing micromotion), median wall time of several calls after compilation; the baselines
  solve this same problem. ``b1_hydraulic_seconds`` is its median over the points.
- **B1**: ``gpjax_pump.solver.solve``, the whole job of the guide's B1: pressures, flow,
  torque and the journal-bearing eccentricities coupled to the gaps (the eccentricity fixed
  point, each iteration a warm-started periodic solve). ``b1_seconds`` is its median.
- **baseline 1, scipy**: ``solve_ivp`` LSODA and BDF on the same jitted right-hand side (in the
  same log-air-pressure state) with the jitted ``jax.jacfwd`` Jacobian, from a cold start (every
  chamber and the suction volume at p_S, the delivery volume at p_D), pitch by pitch (each pitch
  from the shift-relabelled end state, which is the continued integration) until the
  pitch-to-pitch mismatch max |P(p) - S p| is below the same tolerance as ours (1e-4 bar), the
  last pitch sampled at our sample angles for the flow. Wall time after the jit warm-up.
- **baseline 2, plain time integration**: :func:`gpjax_pump.hydraulics.transient.
  transient_until_periodic` (diffrax Kvaerno3, PID 0.3/0.4) from the same cold start to the
  same tolerance, plus one sampled pitch for the flow; after compilation.
- **B5 reference**: LSODA at rtol 1e-10 / atol 1e-11 continued from the LSODA baseline's end
  state until the mismatch is below 1e-5 bar, its last pitch sampled: every volume's pressure at
  every sample angle and the mean delivered flow, against ours (and against each baseline).

A speedup is quoted against the fastest baseline setting whose own accuracy against the
reference (max pressure difference) is no worse than ours, so no baseline wins by being less
accurate ("equal accuracy"); each baseline's setting and accuracy is in the JSON. Progress goes
to stderr; the last line of stdout is the JSON (also written to benchmarks/results/).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from _record import write_record
from scipy.integrate import solve_ivp

import gpjax_pump
from gpjax_pump import units as u
from gpjax_pump.hydraulics import steady as st
from gpjax_pump.hydraulics import transient as tr
from gpjax_pump.solver import build_model, operating_point, solve, solve_hydraulics

TOL_BAR = 1e-4  # the periodic solve's own tolerance (pump.numerics.newton_tol)
REF_TOL_BAR = 1e-5


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def scipy_until_periodic(hyd, op, p_start, method, rtol, atol, tol_bar, phis, max_pitches):
    """Pitch-by-pitch solve_ivp from p_start until |P(p) - S p| < tol_bar; returns a dict with
    the last pitch's samples (Pa), the orbit state, pitches, nfev, njev, seconds."""
    z = hyd.teeth
    alpha = 2.0 * np.pi / z
    w = float(hyd.oil.vapour_floor)
    S = st.shift_matrix(z)
    fun = lambda t, s: np.asarray(tr.rhs_at(t, s, hyd, op))  # noqa: E731
    jac = lambda t, s: np.asarray(tr.rhs_jacobian_at(t, s, hyd, op))  # noqa: E731
    p = np.asarray(p_start, dtype=float)
    s = np.asarray(st.to_log(jnp.asarray(p), w))
    nfev = njev = 0
    res = np.inf
    t0 = time.perf_counter()
    k = 0
    ok = True
    while k < max_pitches and res > tol_bar:
        sol = solve_ivp(
            fun, (0.0, alpha), s, method=method, rtol=rtol, atol=atol, jac=jac, t_eval=phis
        )
        k += 1
        nfev += sol.nfev
        njev += sol.njev
        if not sol.success:
            ok = False
            break
        samples = np.asarray(st.from_log(jnp.asarray(sol.y.T), w))
        p1 = samples[-1]
        res = float(np.max(np.abs(p1 - S @ p)) / u.BAR)
        p0_last = p
        p = S.T @ p1
        s = S.T @ sol.y[:, -1]
    secs = time.perf_counter() - t0
    return {
        "ok": ok and res <= tol_bar,
        "seconds": secs,
        "pitches": k,
        "revolutions": k / z,
        "residual_bar": res,
        "nfev": nfev,
        "njev": njev,
        "samples": samples,
        "p0": p0_last,
        "p_next": p,
    }


def accuracy(samples, flow, ref):
    d = np.abs(np.asarray(samples) - ref["samples"]) / u.BAR
    k, v = np.unravel_index(int(d.argmax()), d.shape)
    return {
        "max_pressure_diff_bar": float(d.max()),
        "at_sample": int(k),
        "at_volume": int(v),
        "flow_diff_pct": float(100.0 * abs(flow - ref["flow"]) / abs(ref["flow"])),
    }


def _plain(x):
    """numpy / jax scalars and arrays as JSON numbers and lists."""
    a = np.asarray(x)
    return a.item() if a.ndim == 0 else a.tolist()


def machine():
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "jax": jax.__version__,
        "diffrax": diffrax.__version__ if hasattr(diffrax, "__version__") else None,
        "devices": [str(d) for d in jax.devices()],
        "gpjax_pump": gpjax_pump.__version__,
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="one point, fewer settings and repeats")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a pump-file key, e.g. --set numerics.steps_per_pitch=120 (repeatable)",
    )
    args = ap.parse_args(argv)

    points = [(2000.0, 150.0, 0.0, 40.0)]
    if not args.quick:
        points += [(1000.0, 50.0, 0.0, 30.0), (3000.0, 250.0, 0.0, 60.0)]
    repeats = 3 if args.quick else 5
    scipy_rtols = [1e-7] if args.quick else [1e-7, 1e-8]
    max_pitches = 60  # 5 revolutions: a cold start settles in ~6 pitches (module notes)

    t = time.perf_counter()
    pump = gpjax_pump.load_pump("ref-8.2cc", overrides=args.set)
    model = build_model(pump)
    jax.block_until_ready(model)
    build_s = time.perf_counter() - t
    log(f"model built in {build_s:.1f} s")
    hyd = model.hydraulics
    z, steps = hyd.teeth, model.options.steps
    alpha = 2.0 * np.pi / z
    phis = alpha * (np.arange(steps) + 1.0) / steps
    phis_j = jnp.asarray(phis)

    until = eqx.filter_jit(tr.transient_until_periodic)
    sampled = eqx.filter_jit(tr.transient)
    k3 = dict(solver=diffrax.Kvaerno3(), pcoeff=0.3, icoeff=0.4)

    rows = []
    compile_s = {}
    for i, pt in enumerate(points):
        name = f"{pt[0]:g}rpm-{pt[1]:g}bar-{pt[3]:g}C"
        op = operating_point(*pt)
        row = {"point": name}

        # --- ours -----------------------------------------------------------------------------
        t = time.perf_counter()
        res = solve_hydraulics(model, op)
        jax.block_until_ready(res)
        if i == 0:
            compile_s["solve_hydraulics"] = time.perf_counter() - t
        times = []
        for _ in range(repeats):
            t = time.perf_counter()
            res = solve_hydraulics(model, op)
            jax.block_until_ready(res)
            times.append(time.perf_counter() - t)

        # The whole B1 job: pressures, flow, torque and the bearing eccentricities, coupled.
        t = time.perf_counter()
        full = solve(model, op)
        jax.block_until_ready(full)
        if i == 0:
            compile_s["solve"] = time.perf_counter() - t
        times_c = []
        for _ in range(repeats):
            t = time.perf_counter()
            full = solve(model, op)
            jax.block_until_ready(full)
            times_c.append(time.perf_counter() - t)
        row["coupled"] = {
            "seconds": statistics.median(times_c),
            "all_seconds": times_c,
            "converged": bool(full.converged),
            "coupling_iterations": int(full.coupling_iterations),
            "torque_Nm": float(full.torque),
            "flow_lpm": float(full.flow) / u.LPM,
        }
        log(
            f"[{name}] coupled {row['coupled']['seconds']:.2f} s (median of {repeats}), "
            f"{row['coupled']['coupling_iterations']} coupling iterations"
        )
        ours = {
            "seconds": statistics.median(times),
            "all_seconds": times,
            "converged": bool(res.converged),
            "iterations": int(res.solution.iterations),
            "residual_bar": float(res.solution.residual),
            "flow_lpm": float(res.flow) / u.LPM,
        }
        ours_samples = np.asarray(res.pitch_pressures)
        log(
            f"[{name}] ours {ours['seconds']:.2f} s (median of {repeats}), "
            f"{ours['iterations']} Newton iterations"
        )

        cold = np.asarray(tr.cold_start(hyd, op))
        w = float(hyd.oil.vapour_floor)
        # jit warm-up of the scipy RHS/Jacobian and the flow (not timed)
        s_c = np.asarray(st.to_log(jnp.asarray(cold), w))
        np.asarray(tr.rhs_at(0.0, s_c, hyd, op))
        np.asarray(tr.rhs_jacobian_at(0.0, s_c, hyd, op))
        tr.delivered_flow(phis_j, jnp.asarray(ours_samples), hyd, op).block_until_ready()

        # --- baseline 1: scipy LSODA / BDF from a cold start ----------------------------------
        base = {}
        for method in ("LSODA", "BDF"):
            for rtol in scipy_rtols:
                r = scipy_until_periodic(
                    hyd, op, cold, method, rtol, rtol, TOL_BAR, phis, max_pitches
                )
                r["flow"] = float(
                    jnp.mean(tr.delivered_flow(phis_j, jnp.asarray(r["samples"]), hyd, op))
                )
                base[f"{method}@{rtol:g}"] = r
                log(
                    f"[{name}] {method} rtol {rtol:g}: {r['seconds']:.1f} s, {r['pitches']} "
                    f"pitches, nfev {r['nfev']}, mismatch {r['residual_bar']:.1e} bar, "
                    f"{'ok' if r['ok'] else 'NOT periodic'}"
                )

        # --- B5 reference: tight LSODA continued from the LSODA baseline ----------------------
        start = base[f"LSODA@{scipy_rtols[0]:g}"]["p_next"]
        ref = scipy_until_periodic(hyd, op, start, "LSODA", 1e-10, 1e-11, REF_TOL_BAR, phis, 24)
        ref["flow"] = float(
            jnp.mean(tr.delivered_flow(phis_j, jnp.asarray(ref["samples"]), hyd, op))
        )
        log(
            f"[{name}] reference LSODA 1e-10: {ref['seconds']:.1f} s, {ref['pitches']} pitches, "
            f"mismatch {ref['residual_bar']:.1e} bar"
        )

        # --- baseline 2: our diffrax transient from the same cold start -----------------------
        t = time.perf_counter()
        tp = until(hyd, op, jnp.asarray(TOL_BAR), 5.0, p0=jnp.asarray(cold), rtol=1e-6, **k3)
        jax.block_until_ready(tp)
        sp = sampled(hyd, op, 1.0 / z, p0=tp.p0, rtol=1e-6, save_phi=phis_j, **k3)
        jax.block_until_ready(sp)
        if i == 0:
            compile_s["transient"] = time.perf_counter() - t
            t = time.perf_counter()
            tp = until(hyd, op, jnp.asarray(TOL_BAR), 5.0, p0=jnp.asarray(cold), rtol=1e-6, **k3)
            jax.block_until_ready(tp)
            sp = sampled(hyd, op, 1.0 / z, p0=tp.p0, rtol=1e-6, save_phi=phis_j, **k3)
            jax.block_until_ready(sp)
        t_dx = time.perf_counter() - t
        dx_flow = float(jnp.mean(tr.delivered_flow(phis_j, sp.p, hyd, op)))
        dx = {
            "seconds": t_dx,
            "solver": "Kvaerno3, PID 0.3/0.4, rtol = atol = 1e-6",
            "ok": bool(tp.converged) and bool(sp.successful),
            "pitches": int(tp.pitches),
            "revolutions": float(tp.revolutions),
            "physical_time_s": float(tp.physical_time(op)),
            "residual_bar": float(tp.residual),
            "num_steps": int(tp.num_steps) + int(sp.num_steps),
            "num_rejected_steps": int(tp.num_rejected_steps) + int(sp.num_rejected_steps),
            "accuracy": accuracy(sp.p, dx_flow, ref),
        }
        log(
            f"[{name}] diffrax transient: {t_dx:.1f} s, {dx['pitches']} pitches, "
            f"{dx['num_steps']} steps ({dx['num_rejected_steps']} rejected)"
        )

        ours["accuracy"] = accuracy(ours_samples, float(res.flow), ref)
        a = ours["accuracy"]
        log(
            f"[{name}] B5 ours vs reference: {a['max_pressure_diff_bar']:.4f} bar (sample "
            f"{a['at_sample']}, volume {a['at_volume']}), flow {a['flow_diff_pct']:.2e} %"
        )
        scipy_rows = {}
        for key, r in base.items():
            scipy_rows[key] = {
                "seconds": r["seconds"],
                "ok": r["ok"],
                "pitches": r["pitches"],
                "revolutions": r["revolutions"],
                "nfev": r["nfev"],
                "njev": r["njev"],
                "residual_bar": r["residual_bar"],
                "accuracy": accuracy(r["samples"], r["flow"], ref),
            }

        # Equal accuracy: the fastest converged scipy setting at least as accurate as ours.
        mine = a["max_pressure_diff_bar"]
        fair = [
            (r["seconds"], k)
            for k, r in scipy_rows.items()
            if r["ok"] and r["accuracy"]["max_pressure_diff_bar"] <= max(mine, 1e-12)
        ]
        if not fair:  # none as accurate: take the most accurate one, and say so
            best = min(scipy_rows, key=lambda k: scipy_rows[k]["accuracy"]["max_pressure_diff_bar"])
            fair = [(scipy_rows[best]["seconds"], best)]
            row["scipy_less_accurate_than_ours"] = True
        scipy_t, scipy_key = min(fair)
        row.update(
            ours=ours,
            scipy=scipy_rows,
            scipy_compared=scipy_key,
            speedup_vs_scipy=scipy_t / ours["seconds"],
            time_integration=dx,
            speedup_vs_time_integration=t_dx / ours["seconds"],
            reference={
                "method": "LSODA rtol 1e-10 atol 1e-11 (log state), continued to 1e-5 bar",
                "seconds": ref["seconds"],
                "pitches": ref["pitches"],
                "residual_bar": ref["residual_bar"],
                "flow_lpm": ref["flow"] / u.LPM,
            },
        )
        log(
            f"[{name}] speedup vs scipy ({scipy_key}) {row['speedup_vs_scipy']:.1f}x, "
            f"vs time integration {row['speedup_vs_time_integration']:.1f}x"
        )
        rows.append(row)

    out = {
        "benchmark": "steady_state",
        "quick": args.quick,
        "pump": "ref-8.2cc",
        "overrides": args.set,
        "steps_per_pitch": steps,
        "tol_bar": TOL_BAR,
        "b1_seconds": statistics.median(r["coupled"]["seconds"] for r in rows),
        "b1_hydraulic_seconds": statistics.median(r["ours"]["seconds"] for r in rows),
        "b1_speedup_vs_scipy": statistics.median(r["speedup_vs_scipy"] for r in rows),
        "b1_speedup_vs_time_integration": statistics.median(
            r["speedup_vs_time_integration"] for r in rows
        ),
        "b5_max_pressure_diff_bar": max(
            r["ours"]["accuracy"]["max_pressure_diff_bar"] for r in rows
        ),
        "b5_flow_diff_pct": max(r["ours"]["accuracy"]["flow_diff_pct"] for r in rows),
        "build_seconds": build_s,
        "compile_seconds": compile_s,
        "points": rows,
        "machine": machine(),
    }
    name = "steady_state" + ("_quick" if args.quick else "") + ("_set" if args.set else "")
    write_record(name, out, default=_plain)


if __name__ == "__main__":
    main()

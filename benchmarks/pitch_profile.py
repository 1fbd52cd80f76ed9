"""Where one pitch of the periodic solve spends its time (the B1/B2 levers), after compilation.

    .venv/bin/python benchmarks/pitch_profile.py [--set KEY=VALUE ...]

ref-8.2cc at 2000 rpm, 150 bar, 40 C, from the solver's initial guess, in one process:

- the right-hand side f (one evaluation, and one inside a 100-step scan, which leaves out the
  dispatch of a single call), its Jacobian as the solver assembles it (each path's two partial
  derivatives, :func:`gpjax_pump.hydraulics.steady.log_jacobian`) and by ``jax.jacfwd`` (one
  tangent per state), the two LU factorisations of a Radau step, one whole Radau step with and
  without its sensitivity;
- one pitch (``steps_per_pitch`` + 6 graded steps) without and with the monodromy matrix;
- the Jacobian's sparsity over the pitch (union over every third step): nonzeros per row,
  and how many colours a greedy column colouring needs without the suction and delivery rows
  (the two volumes every chamber feeds, so they are dense).

Timings are the minimum of several calls (microsecond operations are noisy here). Progress
goes to stderr; the last line of stdout is the JSON (also written to benchmarks/results/).
"""

from __future__ import annotations

import argparse
import sys
import time

import jax
import numpy as np
from _record import write_record

import gpjax_pump
from gpjax_pump.hydraulics import integrate as ig
from gpjax_pump.hydraulics import steady as st
from gpjax_pump.solver import build_model, operating_point


def _min_seconds(fn, *args, repeats=5):
    jax.block_until_ready(fn(*args))  # compile
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn(*args))
        times.append(time.perf_counter() - t)
    return min(times)


def _pick(nodes, i):
    return jax.tree_util.tree_map(lambda x: x[i], nodes)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args(argv)

    pump = gpjax_pump.load_pump("ref-8.2cc", overrides=args.set)
    print("building the model (the first build compiles)", file=sys.stderr, flush=True)
    model = build_model(pump)
    hyd, opts = model.hydraulics, model.options
    op = operating_point(2000.0, 150.0, 0.0, 40.0)
    alpha = 2.0 * np.pi / hyd.teeth
    s0 = st.initial_guess(hyd, op)
    f = st.log_rhs(hyd, op)
    fj = st.log_jacobian(hyd, op)
    method = ig.method(opts.stages)
    nodes, hs = ig.step_nodes(hyd.node, 0.0, alpha, opts.steps, method)
    k = len(ig.GRADING) + 3  # a uniform step
    node, h = _pick(nodes, k), float(hs[k])

    jac_fwd = jax.jit(lambda nd, s: jax.jacfwd(lambda y: f(_pick(nd, 0), y))(s))
    jac = jax.jit(lambda nd, s: fj(_pick(nd, 0), s)[1])
    J = jac(node, s0)

    def scan100(nd, s):
        return jax.lax.scan(lambda c, _: (f(_pick(nd, 0), c * (1.0 + 1e-9)), None), s, None, 100)

    def step_and_sensitivity(nd, s):
        y, fac, Jy, _ = ig.radau_step(f, nd, s, h, opts.stage_newton, method=method, jac=fj)
        return y, ig.step_sensitivity(fac, Jy, h, y)

    ms = {}
    cases = [
        ("f", jax.jit(lambda nd, s: f(_pick(nd, 0), s)), (node, s0), 5),
        ("f_in_scan", jax.jit(lambda nd, s: scan100(nd, s)[0]), (node, s0), 5),
        ("jacobian_assembled", jac, (node, s0), 5),
        ("jacobian_jacfwd", jac_fwd, (node, s0), 5),
        ("lu_factors", jax.jit(lambda J: ig.Factors(J, h, method).cplx), (J,), 5),
        ("radau_step", jax.jit(lambda nd, s: ig.radau_step(
            f, nd, s, h, opts.stage_newton, method=method, jac=fj)[0]), (node, s0), 5),
        ("radau_step_with_sensitivity", jax.jit(step_and_sensitivity), (node, s0), 5),
        ("pitch", jax.jit(lambda s: st.pitch_map(hyd, op, s, opts, False)[0]), (s0,), 3),
        ("pitch_with_monodromy", jax.jit(lambda s: st.pitch_map(hyd, op, s, opts, True)[:2]),
         (s0,), 3),
    ]  # fmt: skip
    for name, fn, a, reps in cases:
        ms[name] = 1e3 * _min_seconds(fn, *a, repeats=reps)
        if name == "f_in_scan":
            ms[name] /= 100.0
        print(f"{name:30s} {ms[name]:9.3f} ms", file=sys.stderr, flush=True)
    n_steps = opts.steps + len(ig.GRADING) - 1

    pattern = np.zeros((len(s0), len(s0)), dtype=bool)
    for i in range(0, n_steps, 3):
        pattern |= np.asarray(jac(_pick(nodes, i), s0)) != 0.0
    rows = pattern[:-2]
    colours: list[list[int]] = []
    for j in range(len(s0)):
        for c in colours:
            if not np.any(rows[:, c].any(axis=1) & rows[:, j]):
                c.append(j)
                break
        else:
            colours.append([j])
    out = {
        "benchmark": "pitch_profile",
        "pump": "ref-8.2cc",
        "overrides": args.set,
        "point": "2000 rpm, 150 bar, 40 C",
        "states": len(s0),
        "steps_per_pitch": n_steps,
        "milliseconds": ms,
        "pitch_ms_per_step": ms["pitch"] / n_steps,
        "jacobian_over_step": ms["jacobian_assembled"] / ms["radau_step"],
        "jacfwd_over_assembled": ms["jacobian_jacfwd"] / ms["jacobian_assembled"],
        "jacobian_nonzeros_per_row": pattern.sum(axis=1).tolist(),
        "colours_without_port_rows": len(colours),
    }
    write_record("pitch_profile", out)


if __name__ == "__main__":
    main()

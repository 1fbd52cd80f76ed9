"""B2 and B4 of the performance guide: a performance map, and compile time with the cache.

    .venv/bin/python benchmarks/sweep.py [--quick] [--vmap] [--b2-only | --b4-only]

- **B2** (in this process): the 60-point map of ref-8.2cc (1000..3500 rpm step 500 x 50..250 bar
  step 50 x 30, 60 degC) solved by :func:`gpjax_pump.maps.sweep` (one chunk over the
  devices, batched the sweep's default way, ``batch="auto"``, and with ``--quick`` or
  ``--vmap`` also vmapped) against a Python loop over the jitted single-point
  :func:`gpjax_pump.solver.solve`, each timed after its compilation (a first call of the
  same shape, not timed). The tables are compared (max relative differences of flow and torque).
  ``--quick``: 2 x 2 x 1 points. The full map is vmapped only with ``--vmap``: on this CPU that
  leg took 5.09 s a point against 1.09 s for map (the last run with it, before the coupled
  solve's relaxation pitches went from three to one), and is there to show it (and that it
  finishes: jaxlib 0.10's batched LAPACK kernels used to deadlock it, see
  :func:`gpjax_pump.hydraulics.integrate.after`). Each leg's record (``legs``) has its
  times, convergence, coupling iterations and its largest flow and torque differences from
  the loop.
- **B4** (fresh subprocesses): ``gpjax-pump sweep`` of a small grid in chunks of equal size,
  twice with the same empty persistent cache (``GPJAX_PUMP_CACHE_DIR`` in a temporary folder):
  cold, then warm. A chunk after the first is pure computation, so the first chunk's excess
  over it is the solve's compilation (cold) or its load from the cache (warm); the time to
  start computing is the process's wall time less the chunks' computation (start-up, imports,
  geometry build, compilation or cache load). ``--quick``: 2n points (n the device count) in
  two chunks of n; otherwise 4n in two chunks of 2n.

``--b4-only`` skips B2 and ``--b2-only`` skips B4 (the skipped figure's keys are null).
Progress goes to stderr; the last line of stdout is the JSON (also written to
benchmarks/results/). The figures are wall times on whatever else the machine is running.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import jax
import numpy as np
from _record import write_record

import gpjax_pump
from gpjax_pump import solver as sim
from gpjax_pump.maps import flatten_row, grid_points, sweep

PUMP = "ref-8.2cc"
FULL_GRID = ([1000, 1500, 2000, 2500, 3000, 3500], [50, 100, 150, 200, 250], [30, 60])
QUICK_GRID = ([1000, 3000], [50, 250], [30])


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def machine():
    return {
        "platform": platform.platform(),
        "python": platform.python_version(),
        "cpu_count": os.cpu_count(),
        "load_average": os.getloadavg() if hasattr(os, "getloadavg") else None,
        "jax": jax.__version__,
        "devices": [str(d) for d in jax.devices()],
        "gpjax_pump": gpjax_pump.__version__,
    }


def b2(grid, vmap):
    pump = gpjax_pump.load_pump(PUMP)
    t = time.perf_counter()
    model = sim.build_model(pump)
    jax.block_until_ready(model)
    build_s = time.perf_counter() - t
    pts = grid_points(*grid)
    n = len(pts)
    log(f"B2: {n} points; model built in {build_s:.1f} s")

    runs = {}
    for mode in ("auto", "vmap") if vmap else ("auto",):
        t = time.perf_counter()
        first = sweep(pump, *grid, model=model, progress=False, batch=mode)
        compile_s = time.perf_counter() - t
        log(f"B2: batched ({first.batch}), first call (compiles) {compile_s:.1f} s")
        t = time.perf_counter()
        again = sweep(pump, *grid, model=model, progress=False, batch=mode)
        seconds = time.perf_counter() - t
        log(f"B2: batched ({again.batch}) {seconds:.1f} s ({seconds / n:.2f} s a point)")
        runs[mode] = (first, again, compile_s, seconds)

    op = lambda p: sim.operating_point(p[0], p[1], 0.0, p[2])  # noqa: E731
    t = time.perf_counter()
    jax.block_until_ready(sim.solve(model, op(pts[0])))
    single_compile_s = time.perf_counter() - t
    log(f"B2: single point, first call (compiles) {single_compile_s:.1f} s")
    rows, times = [], []
    t = time.perf_counter()
    for p in pts:
        t1 = time.perf_counter()
        res = sim.solve(model, op(p))
        rows.append(flatten_row(sim.to_engineering(res)))
        times.append(time.perf_counter() - t1)
    loop_s = time.perf_counter() - t
    log(f"B2: loop {loop_s:.1f} s ({loop_s / n:.2f} s a point)")

    flow_l = np.asarray([r["flow_lpm"] for r in rows])
    torque_l = np.asarray([r["torque_Nm"] for r in rows])
    legs = {}
    for mode, (first, again, compile_s, seconds) in runs.items():
        legs[again.batch if mode == "auto" else mode] = {
            "first_call_seconds": compile_s,
            "seconds": seconds,
            "seconds_per_point": seconds / n,
            "speedup_vs_loop": loop_s / seconds,
            "converged": again.converged,
            "coupling_iterations": again.column("coupling_iterations").tolist(),
            "max_flow_rel_diff_vs_loop": float(
                np.max(np.abs(again.column("flow_lpm") / flow_l - 1))
            ),
            "max_torque_rel_diff_vs_loop": float(
                np.max(np.abs(again.column("torque_Nm") / torque_l - 1))
            ),
            "first_and_second_identical": first.rows == again.rows,
            "chunk_size": again.chunk_size,
            "devices": again.devices,
        }
    batched = runs["auto"][1]
    auto = legs[batched.batch]
    return {
        "points": n,
        "grid": {"speeds_rpm": grid[0], "pressures_bar": grid[1], "temperatures_C": grid[2]},
        "build_seconds": build_s,
        "batched_mode": batched.batch,
        # The headline figures (the last line's b2_* keys) are the default leg's own.
        "batched_seconds": auto["seconds"],
        "batched_seconds_per_point": auto["seconds_per_point"],
        "speedup_batched_vs_loop": auto["speedup_vs_loop"],
        "vmap_seconds": legs["vmap"]["seconds"] if "vmap" in runs else None,
        "legs": legs,
        "single_first_call_seconds": single_compile_s,
        "loop_seconds": loop_s,
        "loop_seconds_per_point": loop_s / n,
        "loop_point_seconds": times,
        "converged_loop": int(sum(bool(r["converged"]) for r in rows)),
        "loop_coupling_iterations": [r["coupling_iterations"] for r in rows],
    }


def _cli_run(out_dir: Path, cache: Path, argv: list[str]) -> dict:
    env = dict(os.environ, GPJAX_PUMP_CACHE_DIR=str(cache))
    env.pop("GPJAX_PUMP_NO_CACHE", None)
    code = "import sys; from gpjax_pump.cli import main; sys.exit(main(sys.argv[1:]))"
    cmd = [sys.executable, "-c", code, "sweep", PUMP, *argv, "--out", str(out_dir), "--json"]
    cmd.append("--no-plot")
    t = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if proc.returncode not in (0, 1):
        raise RuntimeError(f"the sweep command failed ({proc.returncode}): {proc.stderr[-2000:]}")
    summary = json.loads(proc.stdout)
    chunks = summary["chunk_seconds"]
    if len(chunks) < 2:  # no chunk of pure computation to compare the first with
        raise RuntimeError(f"B4 needs two chunks or more, the sweep made {len(chunks)}")
    compute = chunks[-1]
    return {
        "exit_code": proc.returncode,
        "wall_seconds": wall,
        "build_seconds": summary["build_seconds"],
        "devices": summary["devices"],
        "chunk_seconds": chunks,
        "solve_compile_seconds": chunks[0] - compute,
        "start_seconds": wall - compute * len(chunks),
        "converged": summary["converged"],
        "points": summary["points"],
    }


def b4(quick: bool):
    # Two chunks of equal size, each a multiple of the device count (the CLI's, the same as
    # this process's): a chunk's points are sharded over the devices, one point per device
    # and pressure.
    n = len(jax.devices())
    speeds = ",".join(f"{v:.0f}" for v in np.linspace(1000.0, 3500.0, 2 * n))
    pressures = "100" if quick else "100,200"
    argv = ["--speeds-rpm", speeds, "--pressures-bar", pressures, "--temperatures-c", "40"]
    argv += ["--chunk-size", str(n if quick else 2 * n)]
    with tempfile.TemporaryDirectory(prefix="gpjax-pump-b4-") as tmp:
        cache = Path(tmp) / "cache"
        cold = _cli_run(Path(tmp) / "cold", cache, argv)
        log(
            f"B4 cold: {cold['wall_seconds']:.1f} s in all, solve compile "
            f"{cold['solve_compile_seconds']:.1f} s, start {cold['start_seconds']:.1f} s"
        )
        warm = _cli_run(Path(tmp) / "warm", cache, argv)
        log(
            f"B4 warm: {warm['wall_seconds']:.1f} s in all, solve from cache "
            f"{warm['solve_compile_seconds']:.1f} s, start {warm['start_seconds']:.1f} s"
        )
        entries = sum(1 for _ in cache.rglob("*") if _.is_file())
    return {"argv": argv, "cold": cold, "warm": warm, "cache_entries": entries}


# The JSON's B2 keys and the entries of b2()'s record they report.
B2_KEYS = {
    "b2_seconds": "batched_seconds",
    "b2_loop_seconds": "loop_seconds",
    "b2_points": "points",
    "b2_seconds_per_point": "batched_seconds_per_point",
    "b2_loop_seconds_per_point": "loop_seconds_per_point",
    "b2_speedup_vs_loop": "speedup_batched_vs_loop",
    "b2_batch_mode": "batched_mode",
    "b2_vmap_seconds": "vmap_seconds",
}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="4-point map, 2-point compile check")
    ap.add_argument("--b4-only", action="store_true", help="skip B2 (its keys are null)")
    ap.add_argument("--b2-only", action="store_true", help="skip B4 (its keys are null)")
    ap.add_argument(
        "--vmap", action="store_true", help="also time the vmapped batch (always with --quick)"
    )
    args = ap.parse_args(argv)
    grid = QUICK_GRID if args.quick else FULL_GRID

    r2 = None if args.b4_only else b2(grid, args.quick or args.vmap)
    r4 = None if args.b2_only else b4(args.quick)
    b4_keys = {
        "b4_cold_compile_seconds": ("cold", "solve_compile_seconds"),
        "b4_cold_start_seconds": ("cold", "start_seconds"),
        "b4_warm_start_seconds": ("warm", "start_seconds"),
        "b4_warm_load_seconds": ("warm", "solve_compile_seconds"),
        "b4_cold_wall_seconds": ("cold", "wall_seconds"),
        "b4_warm_wall_seconds": ("warm", "wall_seconds"),
    }
    out = {
        "benchmark": "sweep",
        "quick": args.quick,
        "pump": PUMP,
        **{k: None if r2 is None else r2[v] for k, v in B2_KEYS.items()},
        **{k: None if r4 is None else r4[a][b] for k, (a, b) in b4_keys.items()},
        "b2": r2,
        "b4": r4,
        "machine": machine(),
    }
    name = "sweep_quick" if args.quick else "sweep"
    write_record(name + ("_b2" if args.b2_only else "_b4" if args.b4_only else ""), out)


if __name__ == "__main__":
    main()

"""The geometry build's speed figure: building all tables of a pump, after compilation.

    .venv/bin/python benchmarks/geometry.py [--repeats N]

For each reference pump: :func:`gpjax_pump.geometry.build.build_geometry` once to compile (or
to load the compiled build from the persistent cache, when one is on), then ``N`` timed builds
(median reported; the target is under 5 s on a 2-core CPU). The displacement of
every build is checked against the first, so the timed builds did the same work.

Progress goes to stderr; the last line of stdout is the JSON (also written to
benchmarks/results/geometry.json).
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time

import jax
from _record import write_record

import gpjax_pump
from gpjax_pump.geometry.build import build_geometry
from gpjax_pump.pump.loader import list_pumps

PUMPS = ("ref-8.2cc", "ref-16cc")


def log(*a):
    print(*a, file=sys.stderr, flush=True)


def timed_build(pump):
    t = time.perf_counter()
    geo = build_geometry(pump)
    jax.block_until_ready(geo)
    return time.perf_counter() - t, float(geo.displacement)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args(argv)
    rows = {}
    for name in PUMPS:
        if name not in list_pumps():
            continue
        pump = gpjax_pump.load_pump(name)
        first_s, v0 = timed_build(pump)
        log(f"{name}: first build (compiles) {first_s:.1f} s")
        times = []
        for _ in range(args.repeats):
            s, v = timed_build(pump)
            if abs(v / v0 - 1.0) > 1e-12:
                raise RuntimeError(f"{name}: a repeated build gave another displacement")
            times.append(s)
        med = statistics.median(times)
        log(f"{name}: build after compilation {med:.2f} s (median of {len(times)}: {times})")
        rows[name] = {
            "first_seconds": first_s,
            "seconds": med,
            "all_seconds": times,
            "displacement_cc": v0 * 1e6,
        }
    out = {
        "benchmark": "geometry",
        "build_seconds": {k: v["seconds"] for k, v in rows.items()},
        "target_seconds": 5.0,
        "pumps": rows,
        "machine": {
            "platform": platform.platform(),
            "cpu_count": os.cpu_count(),
            "load_average": os.getloadavg() if hasattr(os, "getloadavg") else None,
            "jax": jax.__version__,
            "gpjax_pump": gpjax_pump.__version__,
        },
    }
    write_record("geometry", out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

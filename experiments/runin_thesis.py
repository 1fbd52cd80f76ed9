"""The run-in of both reference pumps with the thesis's schedules, beside the thesis (§7).

    .venv/bin/python experiments/runin_thesis.py [--out DIR] [--library]

Questions:

- What wear zone (deg) and maximum penetration (mm) does the run-in model give each gear of
  ref-8.2cc-new (2000 rpm, 100/200/300 bar) and ref-16cc-new (1500 rpm, 100/220/300 bar), the
  reference pumps as machined, both at 40 degC, beside the thesis's model and CMM measurements
  (Tables 1, 3, 5, 7, 9, 11, 13, 14)?
  Does the driven gear wear more than the driving gear, as measured? Are the zones within the
  measured 60-90 deg and the penetrations within 0.01-0.12 mm?
- How much does repeating each step until the bore stops changing move the result from the
  thesis's single pass?
- Volumetric efficiency and torque before and after the run-in at 1000/250/30 and 2000/150/40
  (rpm/bar/degC).
- How long does a three-step run-in take on this machine (compilation included, and again with
  the program compiled)?

Writes ``DIR/runin_thesis.json`` and ``DIR/runin_thesis.md`` (default
``experiments/results/``). ``--library`` also writes the default reference pumps,
which are the run-in ones (``gpjax_pump/pump/library/ref-8.2cc.toml`` and ``ref-16cc.toml``
with their ``.bore.csv``: the as-machined pump's own file ``ref-*-new.toml``, comments kept,
renamed and naming the worn bore), and the synthetic CMM example made from the 8.2 cc one.
Uses the CLI's persistent compilation cache.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

import gpjax_pump as gp
from gpjax_pump.bench.cmm import cmm_text
from gpjax_pump.cache import enable_compilation_cache
from gpjax_pump.pump.bore import write_bore_profile
from gpjax_pump.pump.loader import pump_path

RESULTS = Path(__file__).resolve().parent / "results"
LIBRARY = pump_path("ref-8.2cc-new").parent
# The as-machined pumps run in, and the default pumps (the run-in ones) that --library writes.
PUMPS = {"ref-8.2cc-new": "ref-8.2cc", "ref-16cc-new": "ref-16cc"}
POINTS = [(1000.0, 250.0, 30.0), (2000.0, 150.0, 40.0)]

# Thesis §7, per sample (No.1-3) and path (Exp 1-3): wear zone extension (deg) and maximum
# penetration (mm), driving then driven; the model's column last (Tables 1, 3, 5, 7, 9, 11).
THESIS = {
    "ref-8.2cc-new": {
        "measured": {
            "driving": {
                "zone": [70, 66, 67, 65, 65, 67, 69, 70, 70],
                "pen": [0.055, 0.058, 0.057, 0.063, 0.061, 0.064, 0.063, 0.065, 0.063],
            },
            "driven": {
                "zone": [75, 73, 73, 84, 85, 85, 72, 73, 76],
                "pen": [0.063, 0.066, 0.064, 0.070, 0.080, 0.074, 0.057, 0.061, 0.063],
            },
        },
        "model": {
            "driving": {"zone": [82.4, 82.0, 81.0], "pen": [0.037, 0.036, 0.037]},
            "driven": {"zone": [84.0, 83.5, 83.0], "pen": [0.038, 0.037, 0.037]},
        },
        # Tables 13 and 14: the averages.
        "table13": {"driving": (67.7, 0.061), "driven": (77.3, 0.066)},
        "table14": {"driving": (81.8, 0.037), "driven": (83.5, 0.037)},
    },
    "ref-16cc-new": {
        "measured": {
            "driving": {
                "zone": [75, 75, 75, 69, 69, 69, 68, 70, 69],
                "pen": [0.083, 0.092, 0.091, 0.075, 0.081, 0.082, 0.071, 0.079, 0.077],
            },
            "driven": {
                "zone": [83, 85, 83, 86, 86, 86, 82, 84, 84],
                "pen": [0.084, 0.096, 0.093, 0.091, 0.099, 0.096, 0.083, 0.092, 0.092],
            },
        },
        "model": {
            "driving": {"zone": [78.8, 78.2, 74.6], "pen": [0.037, 0.038, 0.034]},
            "driven": {"zone": [81.0, 80.5, 77.4], "pen": [0.038, 0.038, 0.034]},
        },
        "table13": {"driving": (71.0, 0.081), "driven": (84.3, 0.092)},
        "table14": {"driving": (77.2, 0.036), "driven": (79.6, 0.037)},
    },
}


def _performance(pump, n, p, t):
    r = gp.to_engineering(gp.simulate(pump, n, p, temperature_degC=t))
    return {
        "converged": r["converged"],
        "flow_lpm": r["flow_lpm"],
        "volumetric_efficiency": r["volumetric_efficiency"],
        "torque_Nm": r["torque_Nm"],
        "hydromechanical_efficiency": r.get("hydromechanical_efficiency"),
        "tip_leakage_lpm": r["leakage_lpm"].get("tip"),
        "tip_interference_um": {g: v["depth_um"] for g, v in r.get("tip_interference", {}).items()},
        "displacement_basis": r["displacement_basis"],
        "displacement_cc": r["displacement_cc"],
        "theoretical_torque_Nm": r["theoretical_torque_Nm"],
    }


def _gears(res):
    return res.to_engineering()["gears"]


def _library(name, res):
    """The run-in reference pump: the as-machined file ``name`` (``ref-*-new``), comments kept,
    renamed to the default pump ``PUMPS[name]`` and naming the worn bore."""
    new = PUMPS[name]
    csv_name = f"{new}.bore.csv"
    steps = ", ".join(f"{s.step.p_delivery_bar:g}" for s in res.steps)
    speed = res.steps[0].step.speed_rpm
    write_bore_profile(
        res.final,
        LIBRARY / csv_name,
        header=(
            f"Bore profile of {new}: the housing of {name} (as machined) after the thesis's\n"
            f"run-in ({speed:g} rpm, {steps} bar, 40 degC), by the run-in model "
            "(gpjax_pump.run_in,\n"
            "experiments/runin_thesis.py --library). OURS: a model result, not a measurement.\n"
            "theta = 0 where the housing starts on the suction side, in each gear's sense of\n"
            "rotation."
        ),
    )
    text = pump_path(name).read_text(encoding="utf-8")
    # The as-machined file's own header, before the description of the pump, is replaced.
    body = text[text.index("# The reference pump: ") :]
    text = body.replace(f'name = "{name}"', f'name = "{new}"', 1)
    old_desc = next(line for line in text.splitlines() if line.startswith("description = "))
    desc = json.loads(old_desc.split("=", 1)[1].strip()).split(", as machined")[0]
    desc += f", run in from {name} ({speed:g} rpm, {steps} bar, 40 degC; thesis schedule)"
    text = text.replace(old_desc, "description = " + json.dumps(desc), 1)
    head = (
        f"# Reference pump {new}: the default reference pump, as a bench sees it: run in.\n"
        "#\n"
        f"# The pump {name} (every value below is its own), with the housing worn by the\n"
        f"# thesis's run-in ({speed:g} rpm, {steps} bar, 40 degC; thesis §5, §7) as the run-in\n"
        f"# model computes it: {csv_name}, written with this file from {name}.toml\n"
        "# by experiments/runin_thesis.py --library. tip_clearance_mm stays the clearance of the\n"
        "# housing as machined, the reference of the wear; with the profile it no longer sets\n"
        "# the bore.\n"
        "#\n"
    )
    text = head + text
    text = text.replace(
        "[housing]\n",
        f'[housing]\nbore_profile_file = "{csv_name}"  # [ours] the run-in bore (see above)\n',
        1,
    )
    (LIBRARY / f"{new}.toml").write_text(text, encoding="utf-8")
    return LIBRARY / f"{new}.toml"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=RESULTS)
    parser.add_argument("--library", action="store_true")
    args = parser.parse_args()
    enable_compilation_cache()
    record: dict = {
        "date": time.strftime("%Y-%m-%d %H:%M:%S"),
        "machine": platform.processor() or platform.machine(),
        "pumps": {},
    }
    for name in PUMPS:
        pump = gp.load_pump(name)
        geo = gp.build_geometry(pump)
        steps = gp.thesis_schedule(pump)
        t0 = time.perf_counter()
        repeated = gp.run_in(pump, steps, geometry=geo, progress=print)
        first_seconds = time.perf_counter() - t0
        t0 = time.perf_counter()
        single = gp.run_in(pump, steps, geometry=geo, max_passes=1)
        single_seconds = time.perf_counter() - t0
        t0 = time.perf_counter()
        again = gp.run_in(pump, steps, geometry=geo)
        warm_seconds = time.perf_counter() - t0
        assert np.array_equal(again.final.radius, repeated.final.radius)
        worn = repeated.pump
        if args.library:
            worn = gp.load_pump(_library(name, repeated))
            if name == "ref-8.2cc-new":
                header = (
                    "SYNTHETIC CMM example (not a measurement): the bore of ref-8.2cc (run in)\n"
                    "as a CMM would record it. Made by experiments/runin_thesis.py --library with\n"
                    "gpjax_pump.bench.cmm.cmm_text: per side two reference circles (ref_A,\n"
                    "ref_B: the bore as machined, in zones the gears never touch) and three\n"
                    "paths L1-L3 of the worn profile, about an axis through (0.25, -0.4) mm at\n"
                    "z = 0 tilted by (2e-4, -1e-4); points every 0.5 deg."
                )
                (LIBRARY / "synthetic-cmm-ref-8.2cc.csv").write_text(
                    cmm_text(pump, worn.housing.bore_profile, header=header), encoding="utf-8"
                )
        perf = {}
        for n, p, t in POINTS:
            key = f"{n:g}rpm_{p:g}bar_{t:g}C"
            before, after = _performance(pump, n, p, t), _performance(worn, n, p, t)
            # The worn pump's own derived displacement differs (its free-flow tip gaps are
            # wider): the efficiencies after are restated against the new pump's displacement.
            q_th = before["flow_lpm"] / before["volumetric_efficiency"]
            after["volumetric_efficiency_new_basis"] = after["flow_lpm"] / q_th
            after["hydromechanical_efficiency_new_basis"] = (
                before["theoretical_torque_Nm"] / after["torque_Nm"]
            )
            perf[key] = {"before": before, "after": after}
            print(name, key, perf[key])
        out = {
            "schedule": [
                {"speed_rpm": s.speed_rpm, "p_delivery_bar": s.p_delivery_bar} for s in steps
            ],
            "repeated": repeated.to_engineering(),
            "single_pass": single.to_engineering(),
            "seconds": {
                "first_run_with_compilation": first_seconds,
                "single_pass_compiled": single_seconds,
                "repeated_compiled": warm_seconds,
            },
            "performance": perf,
            "thesis": THESIS[name],
        }
        g = out["repeated"]["gears"]
        out["checks"] = {
            "driven_zone_exceeds_driving": g["driven"]["wear_zone_deg"]
            > g["driving"]["wear_zone_deg"],
            "driven_penetration_exceeds_driving": g["driven"]["max_penetration_mm"]
            > g["driving"]["max_penetration_mm"],
            "zones_in_60_90_deg": all(60.0 <= g[k]["wear_zone_deg"] <= 90.0 for k in g),
            "penetrations_in_0.01_0.12_mm": all(
                0.01 <= g[k]["max_penetration_mm"] <= 0.12 for k in g
            ),
        }
        record["pumps"][name] = out
        print(name, json.dumps(out["checks"]), out["seconds"])
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "runin_thesis.json").write_text(json.dumps(record, indent=1) + "\n")
    (args.out / "runin_thesis.md").write_text(_markdown(record))
    print(_markdown(record))


def _mean(x):
    return float(np.mean(x))


def _markdown(record) -> str:
    lines = [
        "# Run-in of the reference pumps with the thesis's schedules",
        "",
        f"{record['date']}, {record['machine']}. Model: `gpjax_pump.run_in` (each step "
        "repeated until no pass cuts more than 0.1 um; the thesis's single pass beside it). "
        "Thesis: Tables 1, 3, 5, 7, 9, 11 (three samples x three paths), their averages in "
        "Table 13 (measured) and Table 14 (the thesis's model).",
        "",
        "| pump | gear | zone model [deg] | zone single pass | zone thesis model (T14) | "
        "zone measured (T13; range) | penetration model [mm] | single pass | thesis model "
        "(T14) | measured (T13; range) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, out in record["pumps"].items():
        th = out["thesis"]
        for gear in ("driving", "driven"):
            rep = out["repeated"]["gears"][gear]
            one = out["single_pass"]["gears"][gear]
            meas = th["measured"][gear]
            lines.append(
                f"| {name} | {gear} | {rep['wear_zone_deg']:.1f} | {one['wear_zone_deg']:.1f} | "
                f"{th['table14'][gear][0]} | {th['table13'][gear][0]} ({min(meas['zone'])}-"
                f"{max(meas['zone'])}) | {rep['max_penetration_mm']:.4f} | "
                f"{one['max_penetration_mm']:.4f} | {th['table14'][gear][1]} | "
                f"{th['table13'][gear][1]} ({min(meas['pen'])}-{max(meas['pen'])}) |"
            )
    lines += ["", "Checks (repeated passes):", ""]
    for name, out in record["pumps"].items():
        lines.append(f"- {name}: " + ", ".join(f"{k}: {v}" for k, v in out["checks"].items()))
    lines += [
        "",
        "Steps (penetration added by each step, um, driving / driven; passes):",
        "",
    ]
    for name, out in record["pumps"].items():
        parts = []
        for s in out["repeated"]["steps"]:
            parts.append(
                f"{s['p_delivery_bar']:g} bar: {s['driving']['penetration_added_mm'] * 1e3:.2f}"
                f" / {s['driven']['penetration_added_mm'] * 1e3:.2f} ({s['passes']} passes; "
                f"first pass {s['driving']['first_pass_penetration_added_mm'] * 1e3:.2f} / "
                f"{s['driven']['first_pass_penetration_added_mm'] * 1e3:.2f})"
            )
        lines.append(f"- {name}: " + "; ".join(parts))
    lines += [
        "",
        "Performance before and after the run-in (eta_vol against the new pump's derived "
        "displacement for both, so that it moves with the flow; in brackets the worn pump's own "
        "derived basis; torque N m, flow L/min, tip leakage L/min, tips beyond the bore um):",
        "",
        "| pump | point | eta_vol before | after | torque before | after | flow before | after "
        "| tip leak before | after | tip beyond bore before | after |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, out in record["pumps"].items():
        for key, pp in out["performance"].items():
            b, a = pp["before"], pp["after"]
            tb = "/".join(f"{v:.2f}" for v in b["tip_interference_um"].values())
            ta = "/".join(f"{v:.2f}" for v in a["tip_interference_um"].values())
            lines.append(
                f"| {name} | {key} | {b['volumetric_efficiency']:.4f} | "
                f"{a['volumetric_efficiency_new_basis']:.4f} "
                f"({a['volumetric_efficiency']:.4f}) | {b['torque_Nm']:.3f} | "
                f"{a['torque_Nm']:.3f} | {b['flow_lpm']:.3f} | {a['flow_lpm']:.3f} | "
                f"{_f(b['tip_leakage_lpm'])} | {_f(a['tip_leakage_lpm'])} | {tb} | {ta} |"
            )
    lines += ["", "Run-in time (three steps):", ""]
    for name, out in record["pumps"].items():
        s = out["seconds"]
        lines.append(
            f"- {name}: {s['first_run_with_compilation']:.1f} s with compilation, "
            f"{s['repeated_compiled']:.1f} s compiled (repeated passes), "
            f"{s['single_pass_compiled']:.1f} s single pass"
        )
    return "\n".join(lines) + "\n"


def _f(x):
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.4f}"


if __name__ == "__main__":
    main()

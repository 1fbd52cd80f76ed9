"""Record or compare the ``--json`` outputs of the CLI commands on fixed inputs.

``python tools/golden.py record`` writes ``tests/golden/<command>.json`` from the current code;
``python tools/golden.py compare`` runs the same commands and compares: the same key sets, and
floats equal to 1e-12 relative. Wall times, file paths and the cache state differ between runs
and are left out (see ``VOLATILE``). ``tests/test_golden.py`` runs the same comparison inside
the suite.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "golden"

# Each entry: a name, then the CLI's arguments; "{tmp}" is a fresh folder of the run.
COMMANDS: dict[str, list[str]] = {
    name: args.split()
    for name, args in {
        "check": "check ref-8.2cc --json",
        "oil": "oil --temperature-c 40 --pressure-bar 150 --json",
        "bearing": "bearing --load-N 8000 --speed-rpm 2000 --viscosity-Pa-s 0.03 "
        "--diameter-mm 16 --length-mm 15 --clearance-mm 0.02 --json",
        "geometry": "geometry ref-8.2cc --json",
        "simulate": "simulate ref-8.2cc --speed-rpm 2000 --pressure-bar 150 --json",
        "sweep": "sweep ref-8.2cc --speeds-rpm 1000,2000 --pressures-bar 50,150 "
        "--temperatures-c 40 --out {tmp}/map --no-plot --json",
        "bench_synth": "bench synth ref-8.2cc --speeds-rpm 1000,2000 --pressures-bar 50,150 "
        "--temperatures-c 40 --set lateral_gap.height_mm=0.013 --noise none "
        "--out {tmp}/bench.csv --json",
        "calibrate": "calibrate ref-8.2cc --bench {tmp}/bench.csv --fit lateral_gap.height_mm "
        "--max-steps 8 --json",
    }.items()
}

# Keys whose values are wall times, paths, cache facts or the number of JAX devices the points
# were dealt to (the suite runs on one, the command line on one per core): they change from run
# to run, the answers do not.
VOLATILE = {
    "seconds", "files", "file", "path", "bench", "pump_file", "cache", "cached", "loaded",
    "devices",
}  # fmt: skip
VOLATILE_SUFFIXES = ("_seconds", "_path", "_dir")


def _volatile(key: str) -> bool:
    return key in VOLATILE or key.endswith(VOLATILE_SUFFIXES)


def run(name: str, tmp: Path, exe: list[str] | None = None) -> dict:
    exe = exe or [str(Path(sys.executable).parent / "gpjax-pump")]
    args = [a.replace("{tmp}", str(tmp)) for a in COMMANDS[name]]
    proc = subprocess.run(exe + args, capture_output=True, text=True, cwd=tmp)
    out = json.loads(proc.stdout) if proc.stdout.strip() else {}
    if proc.returncode != 0 or "error" in out:
        raise RuntimeError(f"{name}: exit {proc.returncode}\n{proc.stdout}\n{proc.stderr}")
    return out


def diff(a, b, where: str = "") -> list[str]:
    """Where ``a`` and ``b`` differ: key sets, types, floats beyond 1e-12 relative."""
    out: list[str] = []
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            out.append(f"{where}: keys {sorted(set(a) ^ set(b))} differ")
        for k in set(a) & set(b):
            if not _volatile(k):
                out += diff(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{where}: lengths {len(a)} and {len(b)}")
        for i, (x, y) in enumerate(zip(a, b, strict=False)):
            out += diff(x, y, f"{where}[{i}]")
    elif isinstance(a, bool) or isinstance(b, bool) or isinstance(a, str) or a is None:
        if a != b:
            out.append(f"{where}: {a!r} != {b!r}")
    elif isinstance(a, int | float) and isinstance(b, int | float):
        if abs(a - b) > 1e-12 * max(abs(a), abs(b)) and not (a != a and b != b):
            out.append(f"{where}: {a!r} != {b!r}")
    elif a != b:
        out.append(f"{where}: {a!r} != {b!r}")
    return out


def main(argv: list[str]) -> int:
    mode = argv[0] if argv else "compare"
    names = argv[1:] or list(COMMANDS)
    GOLDEN.mkdir(parents=True, exist_ok=True)
    bad = 0
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for name in names:
            if name == "calibrate" and "bench_synth" not in names:
                run("bench_synth", tmp)
            got = run(name, tmp)
            path = GOLDEN / f"{name}.json"
            if mode == "record":
                path.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
                print(f"recorded {path.name}")
            else:
                problems = diff(json.loads(path.read_text()), got, name)
                bad += bool(problems)
                print(f"{name}: " + ("same" if not problems else "\n  ".join(problems)))
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))

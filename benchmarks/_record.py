"""The one way every benchmark ends: its record in ``benchmarks/results/`` and the same JSON as
the last line of stdout, which is what a comparison between versions reads.

Each run writes two files (best effort: a folder that cannot be written only loses them):

- ``results/YYYY-MM-DD_COMMIT_NAME.json``, the run's record, to be committed: the benchmark's
  figures with the date (UTC), the commit (``git rev-parse --short HEAD``, with ``+dirty`` when
  the working tree has changes) and the machine's load average at the end of the run added;
- ``results/NAME.json``, the same record as the latest run of that benchmark (ignored by git).

A record that exists already (a second run of the same benchmark on the same commit and day)
is not replaced: the new one takes the next free name, ``..._NAME_2.json`` and so on.
``results/history.md`` explains the keys and lists the runs recorded before the scripts wrote
dated records.
"""

from __future__ import annotations

import datetime
import json
import os
import subprocess
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def _git(*args: str) -> str | None:
    try:
        out = subprocess.run(
            ["git", *args],
            cwd=RESULTS.parent,
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip()


def _commit() -> str | None:
    head = _git("rev-parse", "--short", "HEAD")
    if not head:
        return None
    dirty = _git("status", "--porcelain", "--untracked-files=no")
    return head + ("+dirty" if dirty else "")


def _stamp(out: dict) -> dict:
    """``out`` with ``date``, ``commit`` and ``load_average`` first (keys already in ``out``
    win)."""
    load = list(os.getloadavg()) if hasattr(os, "getloadavg") else None
    now = datetime.datetime.now(datetime.UTC)
    stamp = {"date": now.strftime("%Y-%m-%d"), "time_utc": now.strftime("%H:%M:%S")}
    stamp |= {"commit": _commit(), "load_average": load}
    return stamp | out


def _dated_path(name: str, stamp: dict) -> Path:
    commit = (stamp.get("commit") or "nocommit").replace("+", "-")
    base = f"{stamp['date']}_{commit}_{name}"
    path = RESULTS / f"{base}.json"
    k = 2
    while path.exists():
        path = RESULTS / f"{base}_{k}.json"
        k += 1
    return path


def write_record(name: str, out: dict, default=None) -> None:
    """Write ``out`` (stamped with date, commit and load) to its dated record and to
    ``results/{name}.json``, and print it as one line (``default`` as in :func:`json.dumps`,
    for values JSON does not know)."""
    out = _stamp(out)
    text = json.dumps(out, indent=2, default=default) + "\n"
    try:
        RESULTS.mkdir(exist_ok=True)
        _dated_path(name, out).write_text(text)
        (RESULTS / f"{name}.json").write_text(text)
    except OSError:
        pass
    print(json.dumps(out, default=default))

"""The one way every benchmark ends: its record in ``benchmarks/results/NAME.json`` (ignored by
git; best effort, a folder that cannot be written only loses the file) and the same JSON as the
last line of stdout, which is what a comparison between versions reads."""

from __future__ import annotations

import json
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results"


def write_record(name: str, out: dict, default=None) -> None:
    """Write ``out`` to ``results/{name}.json`` and print it as one line (``default`` as in
    :func:`json.dumps`, for values JSON does not know)."""
    try:
        RESULTS.mkdir(exist_ok=True)
        (RESULTS / f"{name}.json").write_text(json.dumps(out, indent=2, default=default) + "\n")
    except OSError:
        pass
    print(json.dumps(out, default=default))

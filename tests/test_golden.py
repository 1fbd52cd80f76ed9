"""The ``--json`` outputs of the commands on fixed inputs equal the recorded ones.

``tests/golden/*.json`` were written by ``python tools/golden.py record``; a change that is meant
to leave the model's answers alone must leave these equal (key sets identical, floats to 1e-12
relative, wall times and paths aside). A change that is meant to alter an answer re-records the
file it alters and says why in its commit.

The commands run in this process with the persistent caches off, so they share the compiled
programs of the other tests.
"""

import json
import sys
from pathlib import Path

import pytest

import gpjax_pump.cli as cli

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
import golden  # noqa: E402

# The calibration compiles its own Jacobian program; tests/test_calibrate.py covers it, and
# `python tools/golden.py compare calibrate` compares its output.
IN_SUITE = ("check", "oil", "bearing", "geometry", "simulate", "sweep")


@pytest.fixture(autouse=True)
def _no_persistent_cache(monkeypatch):
    monkeypatch.setattr(cli, "enable_compilation_cache", lambda: None)


@pytest.mark.parametrize("name", IN_SUITE)
def test_json_output_equals_the_recorded_one(name, capsys, tmp_path):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in golden.COMMANDS[name]]
    code = cli.main(["--no-cache", *argv])
    out, err = capsys.readouterr()
    assert code == 0, err
    got = json.loads(out)
    want = json.loads((golden.GOLDEN / f"{name}.json").read_text())
    assert golden.diff(want, got, name) == []


def test_diff_sees_a_changed_float_and_a_missing_key():
    want = {"a": 1.0, "b": {"c": [1.0, 2.0]}, "seconds": 3.0}
    assert golden.diff(want, {"a": 1.0, "b": {"c": [1.0, 2.0]}, "seconds": 9.0}) == []
    assert golden.diff(want, {"a": 1.0 + 1e-9, "b": {"c": [1.0, 2.0]}, "seconds": 3.0})
    assert golden.diff(want, {"a": 1.0, "b": {}, "seconds": 3.0})

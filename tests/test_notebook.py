"""The quick-start notebook runs top to bottom in a fresh kernel (so it cannot rot).

The kernel is a new process that compiles everything again; it shares the test suite's
persistent compilation cache (``GPJAX_PUMP_CACHE_DIR`` pointed at it), so a second run loads the
compiled solves instead. A missing Jupyter kernel is a failure with a message, never a skip.
"""

from __future__ import annotations

import os
from pathlib import Path

import nbformat
import pytest

from gpjax_pump.cache import cache_dir, cache_disabled_by_env

NOTEBOOK = Path(__file__).resolve().parents[1] / "notebooks" / "01_quickstart.ipynb"
CELL_TIMEOUT_S = 900


def test_quickstart_notebook_executes(monkeypatch, tmp_path):
    from jupyter_client.kernelspec import NoSuchKernel
    from nbclient import NotebookClient

    nb = nbformat.read(NOTEBOOK, as_version=4)
    kernel = nb.metadata.get("kernelspec", {}).get("name", "python3")
    if not cache_disabled_by_env():
        # The same folder conftest.py gives this process (a sibling of the CLI's cache).
        monkeypatch.setenv("GPJAX_PUMP_CACHE_DIR", os.fspath(cache_dir().parent / "jax-tests"))
    client = NotebookClient(
        nb,
        timeout=CELL_TIMEOUT_S,
        kernel_name=kernel,
        resources={"metadata": {"path": str(tmp_path)}},
    )
    try:
        client.execute()
    except NoSuchKernel as e:
        pytest.fail(
            f"no Jupyter kernel {kernel!r} to run {NOTEBOOK.name}: install ipykernel in this "
            f"environment (python -m ipykernel install --sys-prefix) ({e})"
        )
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    text = "".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream")
    assert "converged True" in text and "4 points, 4 converged" in text
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) == 5  # the point's five figures

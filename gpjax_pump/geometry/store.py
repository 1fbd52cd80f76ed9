"""Built geometry kept on disk between runs, so a second CLI run of the same pump skips the build.

Building the tables takes a few seconds after compilation (and loading that compilation from
JAX's persistent cache more); for the command line, where every run starts a fresh process,
that is most of the time before any solving starts. :func:`load_or_build` keeps the built
:class:`~.build.Geometry` in a folder (the CLI puts it beside its compilation cache and turns
both off together), under a key that covers everything the build depends on: every value and
static field of the pump, the source of the geometry code, of the pump model and of its gear
relations (:mod:`gpjax_pump.pump.involute`), and the jax and gpjax_pump versions. Any change
gives a new key, so a stale table is never read; an entry that cannot be read is rebuilt. It is
a cache only: a failure to write is ignored.
"""

from __future__ import annotations

import functools
import hashlib
import os
import pickle
from pathlib import Path

import equinox as eqx
import jax
import numpy as np

from ..cache import store_pickle
from ..pump.model import Pump
from .build import Geometry, build_geometry

__all__ = ["geometry_key", "load_or_build"]


@functools.lru_cache(maxsize=1)
def _source_digest() -> bytes:
    here = Path(__file__).resolve().parent
    pump = here.parent / "pump"
    files = sorted(here.glob("*.py")) + [pump / "involute.py", pump / "model.py"]
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.digest()


def geometry_key(pump: Pump) -> str:
    """A hex digest of everything the geometry of ``pump`` depends on."""
    from .._version import __version__

    h = hashlib.sha256()
    # The structure and the static fields (their values print in full) ...
    h.update(eqx.tree_pformat(pump, short_arrays=True).encode())
    # ... and every array leaf's exact bytes.
    for leaf in jax.tree_util.tree_leaves(pump):
        a = np.asarray(leaf)
        h.update(f"{a.dtype}{a.shape}".encode())
        h.update(a.tobytes())
    h.update(_source_digest())
    h.update(f"jax {jax.__version__} gpjax_pump {__version__}".encode())
    return h.hexdigest()


def load_or_build(pump: Pump, folder: str | os.PathLike) -> tuple[Geometry, bool]:
    """The geometry of ``pump`` from ``folder`` if it was built before, else built and stored.

    Returns (geometry, loaded). A pump with traced values (inside a transformation) is always
    built, never stored.
    """
    if any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves(pump)):
        return build_geometry(pump), False
    folder = Path(folder)
    path = folder / f"{geometry_key(pump)}.pkl"
    try:
        with open(path, "rb") as fh:
            geo = pickle.load(fh)
        if isinstance(geo, Geometry):
            return geo, True
    except Exception:  # absent, truncated or from an incompatible version: build instead
        pass
    geo = build_geometry(pump)
    jax.block_until_ready(geo)
    store_pickle(path, geo)
    return geo, False

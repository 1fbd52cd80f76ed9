"""Shared test set-up: float64 on, and the two reference pumps loaded once per test run."""

import os

import pytest

# One CPU device in the test process and the processes it starts (the library's default is one
# per core, which the map would shard over): every test then shares the single-device
# programs of the persistent cache. The sharded map has its own test with two forced devices
# (tests/test_sweep.py), the default count its own in tests/test_config.py.
os.environ.setdefault("GPJAX_PUMP_CPU_DEVICES", "1")

import gpjax_pump  # noqa: E402, F401  (importing the package enables float64 in JAX)
from gpjax_pump.cache import cache_dir, enable_compilation_cache
from gpjax_pump.pump.loader import load_pump

# Compilation dominates the suite (the geometry tables, the periodic solve single and batched,
# its tangent). The tests keep JAX's persistent cache in a folder of their own next to the
# CLI's, so a second run on the same machine loads the executables instead of compiling them;
# GPJAX_PUMP_NO_CACHE=1 runs everything cold. Results do not depend on it.
enable_compilation_cache(cache_dir().parent / "jax-tests")

# The defaults are the run-in pumps (bore profiles); the -new ones are the same pumps as
# machined (circular bores), for the tests about a new pump.
REFERENCE_PUMPS = ("ref-8.2cc", "ref-16cc", "ref-8.2cc-new", "ref-16cc-new")


@pytest.fixture(scope="session")
def reference_pumps():
    """``{name: Pump}`` for the named reference pumps, run in and as machined, loaded once."""
    return {name: load_pump(name) for name in REFERENCE_PUMPS}

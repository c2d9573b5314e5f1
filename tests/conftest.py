"""Shared test fixtures; tests marked `gpu` run only where a GPU is present or NEUROJAX_MJX_TESTS=1."""
import os
import tempfile
from pathlib import Path

import pytest

GOLDEN = Path(__file__).parent / "golden"
# commands run in-process keep compiled programs in a folder of this test session, not the user's cache
os.environ["NEUROJAX_CACHE_DIR"] = tempfile.mkdtemp(prefix="neurojax-test-cache-")
os.environ.pop("JAX_COMPILATION_CACHE_DIR", None)


@pytest.fixture
def golden_dir() -> Path:
    return GOLDEN


def pytest_collection_modifyitems(config, items):
    if os.environ.get("NEUROJAX_MJX_TESTS") == "1" or not any(item.get_closest_marker("gpu") for item in items):
        return
    import jax
    if any(d.platform == "gpu" for d in jax.devices()):
        return
    skip = pytest.mark.skip(reason="MJX closed loop: minutes of compile on a CPU; runs on the GPU "
                                   "(benchmarks/gpu_eval.sh envtest) or with NEUROJAX_MJX_TESTS=1")
    for item in items:
        if item.get_closest_marker("gpu"):
            item.add_marker(skip)

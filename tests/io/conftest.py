"""Fixtures of the gearml.io tests.

pytest imports this conftest with its folder first on ``sys.path`` (rootdir-relative
"prepend" import mode, no ``__init__.py``), so the tests below it, tests/io/formats
included, import the shared test data as ``from recording_files import ...``.
"""

import os
from datetime import timedelta

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

from gearml.io import sources, streaming
from gearml.io.formats import text
from recording_files import FS_STREAM, N_STREAM

# The readers' property tests (test_readers_fuzz.py). "ci", the default: few examples,
# the same ones every run (derandomize: a shared CI box must not fail on a new draw that
# a rerun would not repeat), a deadline generous for a loaded 2-core machine.
# HYPOTHESIS_PROFILE=fuzz: thousands of fresh random examples, for a hunt.
settings.register_profile("ci", max_examples=40, deadline=timedelta(seconds=5), derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("fuzz", max_examples=3000, deadline=timedelta(seconds=5),
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture
def small_blocks(monkeypatch):
    """Blocks far smaller than the files, so every split and seam is exercised."""
    monkeypatch.setattr(sources, "READ_BLOCK_BYTES", 4096)
    monkeypatch.setattr(streaming, "CHECK_BLOCK_SAMPLES", 1000)
    monkeypatch.setattr(text, "TEXT_BLOCK_BYTES", 7000)


@pytest.fixture
def sig():
    rng = np.random.default_rng(0)
    t = np.arange(N_STREAM) / FS_STREAM
    return np.stack([np.sin(2 * np.pi * 97.0 * t) + 0.1 * rng.standard_normal(N_STREAM),
                     (np.sin(2 * np.pi * 5.0 * t) > 0.99).astype(float) * 5.0
                     + 0.01 * rng.standard_normal(N_STREAM)])

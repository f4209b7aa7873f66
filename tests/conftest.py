"""Test-suite settings: markers, and the hypothesis profile (``HORDE_HYPOTHESIS_PROFILE``).

The default profile keeps property tests to a few seconds in ``make test``; ``make fuzz`` runs
the fuzz tests with ``HORDE_HYPOTHESIS_PROFILE=fuzz``, many more examples each.
"""

from __future__ import annotations

import os

import pytest
from hypothesis import HealthCheck, settings

# make test draws the same examples on every run (a red CI is reproducible, never a fluke of
# the draw); make fuzz explores new ones each time
settings.register_profile("default", max_examples=40, deadline=None, derandomize=True)
settings.register_profile(
    "fuzz", max_examples=2000, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("HORDE_HYPOTHESIS_PROFILE", "default"))


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "subprocess: runs an experiment's CLI in a subprocess (seconds, not minutes)"
    )
    config.addinivalue_line("markers", "fuzz: hypothesis fuzzing of the public API")
    config.addinivalue_line(
        "markers",
        "slow: minutes of CPU; `make test` leaves them out, `make test-slow` (run by CI) runs them",
    )

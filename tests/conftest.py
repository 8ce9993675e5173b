"""Shared fixtures: the bundled networks and short real-SUMO runs, cached per session."""
from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

# CI (HYPOTHESIS_PROFILE=ci, set by .ci/run) draws the same examples on every run, so a red CI
# is a change in the code or in a dependency, never a lucky draw; locally the draws stay random.
settings.register_profile("ci", derandomize=True, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))

ROOT = Path(__file__).resolve().parent.parent
XXJH = ROOT / "networks" / "xxjh.net.xml"
TJUNCTION = ROOT / "networks" / "tjunction.net.xml"


@pytest.fixture(scope="session")
def xxjh_net() -> Path:
    return XXJH


@pytest.fixture(scope="session")
def tjunction_net() -> Path:
    return TJUNCTION


@pytest.fixture(scope="session")
def skewed_net() -> Path:
    """Four arms meeting at 70°: a two-lane priority main road, a one-lane minor road."""
    return ROOT / "networks" / "skewed.net.xml"


@pytest.fixture(scope="session")
def fourarm2lane_net() -> Path:
    """Four arms, two lanes per approach, right_before_left."""
    return ROOT / "networks" / "fourarm2lane.net.xml"


@pytest.fixture(scope="session")
def yjunction_net() -> Path:
    """Held-out Y-junction: three one-lane arms 120 degrees apart, right_before_left."""
    return ROOT / "networks" / "yjunction.net.xml"


@pytest.fixture(scope="session")
def corridor_net() -> Path:
    """Two junctions 100 m apart: A priority, B allway_stop."""
    return ROOT / "networks" / "corridor.net.xml"

"""Shared fixtures: the bundled networks and short real-SUMO runs, cached per session."""
from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
XXJH = ROOT / "networks" / "xxjh.net.xml"
TJUNCTION = ROOT / "networks" / "tjunction.net.xml"


@pytest.fixture(scope="session")
def xxjh_net() -> Path:
    return XXJH


@pytest.fixture(scope="session")
def tjunction_net() -> Path:
    return TJUNCTION

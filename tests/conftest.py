"""Shared fixtures: scenarios shortened for the suite."""

import pathlib

import pytest

from m2v2.scenario import load_scenario

ROOT = pathlib.Path(__file__).resolve().parent.parent
DIAGRAMS = ROOT / "diagrams"


@pytest.fixture
def stand_scenario():
    """diagrams/stand.yaml as a fresh Scenario."""
    return load_scenario(DIAGRAMS / "stand.yaml")

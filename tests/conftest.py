"""Shared fixtures: scenarios shortened for the suite."""

import pathlib

import pytest

from m2v2.experiments.scenario import load_scenario

ROOT = pathlib.Path(__file__).resolve().parent.parent
DIAGRAMS = ROOT / "diagrams"


@pytest.fixture
def stand_scenario():
    """diagrams/stand.yaml as a fresh Scenario."""
    return load_scenario(DIAGRAMS / "stand.yaml")


# CI runs the property tests on a fixed set of examples so that main stays reproducibly
# green; locally every run draws new ones.
import os  # noqa: E402

from hypothesis import settings  # noqa: E402

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

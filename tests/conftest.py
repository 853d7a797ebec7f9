"""Shared fixtures: scenarios shortened for the suite."""

import pathlib

ROOT = pathlib.Path(__file__).resolve().parent.parent
DIAGRAMS = ROOT / "diagrams"


def push(start: float, impulse: float, direction, duration: float = 0.1) -> str:
    """A scenario override (YAML text) replacing the pushes with one push at the hips."""
    d = ", ".join(f"{float(c):g}" for c in (*direction, 0.0)[:3])
    return f"pushes: [{{start: {start:g}, duration: {duration:g}, impulse: {impulse:g}, direction: [{d}]}}]"


# CI runs the property tests on a fixed set of examples so that main stays reproducibly
# green; locally every run draws new ones.
import os  # noqa: E402

from hypothesis import settings  # noqa: E402

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")

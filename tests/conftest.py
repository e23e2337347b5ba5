"""Shared fixtures and hypothesis settings for the test suite."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, settings

THIRD_PARTY = Path(__file__).resolve().parents[1] / "examples" / "third_party_device"
"""The complete example plug-in package that the docs walk through."""

settings.register_profile(
    "default", max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile("ci", max_examples=200, deadline=None, derandomize=True)
# benchmarks/mutation_table.py: fewer, fixed examples, so a verdict never depends on luck
settings.register_profile("mutation", max_examples=40, deadline=None, derandomize=True,
                          suppress_health_check=[HealthCheck.too_slow])
settings.load_profile(os.environ.get("TREMOR_RIG_HYPOTHESIS_PROFILE")
                      or ("ci" if os.environ.get("CI") else "default"))


@pytest.fixture(scope="session")
def third_party_site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The example package pip-installed into a temporary folder (not the environment),
    once for the whole session."""
    source = tmp_path_factory.mktemp("source") / "third_party_device"
    shutil.copytree(THIRD_PARTY, source, ignore=shutil.ignore_patterns("__pycache__"))
    target = tmp_path_factory.mktemp("site")
    process = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation",
         "--no-index", "--quiet", "--target", str(target), str(source)],
        capture_output=True, text=True,
    )
    assert process.returncode == 0, process.stderr
    return target


def _assert_json_close(found: Any, stored: Any, where: str) -> None:
    """Nested JSON values equal, floats to 1e-9 (relative or absolute), NaN equal to NaN;
    ``where`` names the first value that differs."""
    if isinstance(stored, dict):
        assert isinstance(found, dict) and sorted(found) == sorted(stored), where
        for key in stored:
            _assert_json_close(found[key], stored[key], f"{where}.{key}")
    elif isinstance(stored, list):
        assert isinstance(found, list) and len(found) == len(stored), where
        for i, (a, b) in enumerate(zip(found, stored, strict=True)):
            _assert_json_close(a, b, f"{where}[{i}]")
    elif isinstance(stored, float) and not isinstance(found, bool):
        assert isinstance(found, int | float), where
        assert found == pytest.approx(stored, rel=1e-9, abs=1e-9, nan_ok=True), \
            f"{where}: {found!r} != {stored!r}"
    else:
        assert found == stored, f"{where}: {found!r} != {stored!r}"


@pytest.fixture
def assert_json_close() -> Callable[[Any, Any, str], None]:
    """The comparison of stored reference values (`_assert_json_close`)."""
    return _assert_json_close

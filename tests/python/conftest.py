"""Shared fixtures: where the real motion capture lives."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="session")
def mocap_dir() -> Path:
    """../shared/mocap beside the checkout (or $AIP_MOCAP_DIR); required in CI, else skipped."""
    path = Path(os.environ.get("AIP_MOCAP_DIR", REPO_ROOT.parent / "shared" / "mocap")).resolve()
    if not path.is_dir():
        message = f"motion capture folder {path} is missing (set AIP_MOCAP_DIR)"
        if os.environ.get("CI"):
            pytest.fail(message)
        pytest.skip(message)
    return path

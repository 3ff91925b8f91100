"""Shared test set-up: the factories package (tests/factories, on the path through pyproject's
``pythonpath``) builds tiny plybooks, cells, plans and runs in code; the fixtures below hand the
bundled files to the tests that need them."""

from __future__ import annotations

from pathlib import Path

import pytest

from pipeline import resources


@pytest.fixture(scope="session")
def sample_plybook() -> Path:
    """The bundled 23-ply fuselage-section sample."""
    return resources.sample_plybook()


@pytest.fixture(scope="session")
def default_cell_path() -> Path:
    """The bundled default cell file."""
    return resources.default_cell()

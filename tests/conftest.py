"""Shared test set-up: the factories package (tests/factories, on the path through pyproject's
``pythonpath``) builds tiny plybooks, cells, plans and runs in code; the fixtures below hand the
bundled files to the tests that need them, and the collection hook below orders the tests for
the workers of pyproject's ``-n auto``."""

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


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The tests marked ``slow`` first (in their order, then the others in theirs): the workers of
    ``-n auto`` (pyproject's addopts) share them out from the start, instead of one of them running
    the last long test alone while the others are done."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)

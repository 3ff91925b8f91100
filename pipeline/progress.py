"""How long loops report progress: the libraries call a ``ProgressFn``; only the CLI draws it."""

from __future__ import annotations

from typing import Callable, Optional

ProgressFn = Callable[[str, float, float], None]
"""``progress(label, done, total)``: a library reports long loops through this; the CLI draws it."""


def no_progress(label: str, done: float, total: float) -> None:
    """The default progress callback: draws nothing."""


def progress_or_silent(progress: Optional[ProgressFn]) -> ProgressFn:
    return progress or no_progress

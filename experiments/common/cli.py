"""Every experiment's command line: ``cli(Settings, "experiments.<name>")``, plain
:func:`tyro.cli` with the usage line ``python -m experiments.<name>``."""

from __future__ import annotations

from typing import Any, TypeVar

import tyro

__all__ = ["cli"]

T = TypeVar("T")


def cli(settings: type[T], module: str, args: list[str] | None = None, **kwargs: Any) -> T:
    """Parse ``args`` (default: the command line) into ``settings`` for ``python -m module``."""
    return tyro.cli(settings, prog=f"python -m {module}", args=args, **kwargs)

"""Checks of settings values that experiments share, with the messages every experiment gives.

Each raises a ``ValueError`` naming the setting, what it got and what is allowed (the team's
rule for bad input), so that a settings dataclass's ``__post_init__`` reads as a list of
constraints.
"""

from __future__ import annotations

__all__ = ["check_positive_int"]


def check_positive_int(name: str, value: object) -> None:
    """Raise ``ValueError`` unless ``value`` is an int ≥ 1 (a bool is not an int here)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise ValueError(f"{name} must be a positive int; got {value!r}")

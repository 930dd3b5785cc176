"""Small checks of user input shared by the engine's modules."""

from __future__ import annotations

import numbers


def is_real(value) -> bool:
    """Whether ``value`` is a real number (Python or numpy scalar); ``True``/``False`` are not numbers here."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)

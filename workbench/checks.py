"""Small checks of user input shared by the engine's modules."""

from __future__ import annotations

import math
import numbers


def is_real(value) -> bool:
    """Whether ``value`` is a real number (Python or numpy scalar); ``True``/``False`` are not numbers here."""
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def is_positive(value, *, allow_inf: bool = False) -> bool:
    """Whether ``value`` is a real number > 0 (finite unless ``allow_inf``; NaN never)."""
    return is_real(value) and value > 0 and (allow_inf or math.isfinite(value))

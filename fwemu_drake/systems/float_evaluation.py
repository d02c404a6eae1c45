"""What the blocks that compute on floats share, whatever scalar type their Drake form has.

This module owns :func:`float_value` and :func:`float_vector` (an input's value as floats: a float's, or an
AutoDiffXd's value) and :func:`cached_slice_output` (an output port's calculator that copies a slice of a cached
evaluation).
"""

from collections.abc import Callable, Iterable

import numpy as np
from pydrake.systems.framework import CacheEntry


def float_value(value: object) -> float:
    """``value`` as a float: itself, or an AutoDiffXd's value (its derivatives dropped)."""
    return float(value.value()) if hasattr(value, "value") else float(value)


def float_vector(values: Iterable) -> np.ndarray:
    """A vector's entries as floats (:func:`float_value` of each)."""
    return np.array([float_value(v) for v in values])


def cached_slice_output(cache: CacheEntry, offset: int, size: int) -> Callable:
    """The calculator of an output port that holds entries ``offset … offset + size − 1`` of the vector
    ``cache`` (a cache entry) evaluates to in the port's context."""
    def calc(context, output):
        output.SetFromVector(cache.Eval(context)[offset : offset + size])
    return calc

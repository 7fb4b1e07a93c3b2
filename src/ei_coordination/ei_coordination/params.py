"""Constant parameters handed to the compiled kernels.

Each kernel's constants are declared as a ``NamedTuple`` (readable, typed, built from
the config).  Crossing into numba, a namedtuple is re-typed field by field on every
call (~2.5 us); a one-element structured array costs a fraction of that, and inside the
kernel ``p = params[0]`` reads ``p.field`` just the same.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


def as_record(params: NamedTuple) -> np.ndarray:
    """A one-element structured array with the namedtuple's fields (float64 / int64)."""
    fields = [(name, np.int64 if isinstance(v, (int, np.integer)) and not isinstance(v, bool)
               else np.float64) for name, v in zip(params._fields, params)]
    out = np.zeros(1, dtype=np.dtype(fields, align=True))
    for name, v in zip(params._fields, params):
        out[name] = v
    return out

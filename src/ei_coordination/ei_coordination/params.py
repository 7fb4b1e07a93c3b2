"""What crosses into the compiled kernels, by name.

* Constants: each kernel's constants are declared as a ``NamedTuple`` (readable, typed,
  built from the config).  Crossing into numba, a namedtuple is re-typed field by field
  on every call (~2.5 us); a one-element structured array (:func:`as_record`) costs a
  fraction of that, and inside the kernel ``p = params[0]`` reads ``p.field`` just the
  same.
* Arguments: a kernel called every tick with the same arrays gets them as a tuple built
  once and splatted (``kernel(tick, *args)``); :func:`positional` builds that tuple from
  the arguments *by name*, matched against the kernel's own parameter names, so a
  reordered signature can never be fed the wrong array, and the call costs what it did.
* Tuples of arrays that a kernel indexes (a batch's fields as one argument), and the
  worlds' and sensing's float constants (a ``NamedTuple`` turned into a float64 array),
  are indexed with named constants derived from the one field list that also builds
  them.  Why not records there too: a record nested in the argument tuples of a kernel
  called every tick is re-typed on each call; measured with ``scripts/bench_headless.py``
  the default world's step was 5-9% slower with its constants as a record (world
  replaying the trial 0.401-0.413 s against 0.374-0.378 s) and back to 0.387 s as an array.
"""

from __future__ import annotations

import inspect
from typing import Any, Callable, NamedTuple

import numpy as np


def positional(kernel: Callable, skip: int = 0, /, **named: Any) -> tuple:
    """The arguments of ``kernel`` after its first ``skip`` parameters, given by name, as
    a tuple in the kernel's parameter order.  Every parameter must be named, and only
    parameters: a missing or unknown name is a TypeError at once, not a wrong array."""
    fn = getattr(kernel, "py_func", kernel)  # a numba dispatcher's Python function
    names = list(inspect.signature(fn).parameters)[skip:]
    missing, unknown = [n for n in names if n not in named], [n for n in named if n not in names]
    if missing or unknown:
        raise TypeError(f"{fn.__name__}: arguments missing {missing}, unknown {unknown}")
    return tuple(named[n] for n in names)


def as_record(params: NamedTuple) -> np.ndarray:
    """A one-element structured array with the namedtuple's fields (float64 / int64)."""
    fields = [(name, np.int64 if isinstance(v, (int, np.integer)) and not isinstance(v, bool)
               else np.float64) for name, v in zip(params._fields, params)]
    out = np.zeros(1, dtype=np.dtype(fields, align=True))
    for name, v in zip(params._fields, params):
        out[name] = v
    return out

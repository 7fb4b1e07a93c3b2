"""Kernel arguments by name: ``params.positional`` orders them by the kernel's own
signature, and a missing or unknown name fails at once instead of feeding a wrong array."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from ei_coordination.controller import PERCEPTION_ARRAYS, P_OFFSET, P_STARTS, Perception
from ei_coordination.params import positional
from ei_msgs_py.records import CMD_METHOD, CMD_V, COMMAND_ARRAYS, Command


@njit
def _kernel(tick, a, b, c):
    return tick * 100 + a * 10 + b - c


def test_arguments_follow_the_signature_not_the_call():
    args = positional(_kernel, 1, c=3, a=1, b=2)
    assert args == (1, 2, 3) and _kernel(5, *args) == 509


def test_a_missing_or_unknown_argument_is_refused():
    with pytest.raises(TypeError, match=r"missing \['c'\]"):
        positional(_kernel, 1, a=1, b=2)
    with pytest.raises(TypeError, match=r"unknown \['d'\]"):
        positional(_kernel, 1, a=1, b=2, c=3, d=4)


def test_the_batch_tuples_are_indexed_by_their_field_names():
    p = Perception.empty(3)
    assert p.arrays[P_STARTS] is p.starts and p.arrays[P_OFFSET] is p.conflict_offset
    assert len(p.arrays) == len(PERCEPTION_ARRAYS)
    c = Command.zeros(2)
    assert c.arrays[CMD_V] is c.v and c.arrays[CMD_METHOD] is c.method
    assert len(c.arrays) == len(COMMAND_ARRAYS)
    assert np.shares_memory(c.arrays[CMD_V], c.v)

"""A kernel that compiles says so once, with the time it took; a cached one is silent
(issue 24, item 3)."""

from __future__ import annotations

import io

from numba import njit

from ei_sim.cli.notices import CompileNotice


def test_a_compile_is_announced_once_with_its_time():
    @njit(cache=False)
    def inner(x):
        return x + 1

    @njit(cache=False)
    def outer(x):
        return inner(x) * 2

    out = io.StringIO()
    with CompileNotice(out) as notice:
        assert outer(1) == 4
        assert outer(2.5) == 7.0  # a second signature: a second compile, no second notice
    lines = out.getvalue().splitlines()
    assert len(lines) == 2, lines
    assert lines[0].startswith("ei-forage: compiling the numba kernels")
    assert lines[1].startswith("ei-forage: kernels compiled in ") and " s (" in lines[1]
    assert notice.kernels >= 2 and notice.seconds > 0


def test_nothing_is_said_when_nothing_compiles():
    @njit(cache=False)
    def f(x):
        return x

    f(1)  # compiled before the notice opens
    out = io.StringIO()
    with CompileNotice(out):
        f(2)
    assert out.getvalue() == ""

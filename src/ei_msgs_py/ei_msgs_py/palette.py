"""The project's one palette: every figure and the live view take their colours here.

A coordination method's colour is the one it registered with
(:meth:`ei_msgs_py.records.Method.register`: ``color`` for figures, ``rgba`` for the
arena markers): Noise yellow, Aggression red, Repel purple.  A robot's other states,
the pucks and the home have theirs below.  A selector that *is* a method (the fixed
selectors ``noise``, ``aggression``, ``repel``) is drawn in that method's colour in
every figure, so Noise is yellow in the report, in Figure 2, in the game's plots and
in the live view; the learning selectors have colours no method uses.

Pure: no plotting library here (matplotlib takes these hex strings, the web view the
same values as CSS, :func:`as_json`).
"""

from __future__ import annotations

import hashlib

from ei_msgs_py.records import Method

__all__ = ["DEAD", "DEAD_RGBA", "FORAGING", "FORAGING_RGBA", "HOME", "HOME_RGBA", "PUCK",
           "PUCK_RGBA", "SELECTORS", "as_json", "method_color", "rgba_css", "selector_color"]

FORAGING = "#3373e6"  # a robot at its task (no method): blue
FORAGING_RGBA = (0.20, 0.45, 0.90, 1.0)
DEAD = "#262626"  # out of fuel: dark grey
DEAD_RGBA = (0.15, 0.15, 0.15, 1.0)
PUCK = "#ff8c00"  # orange
PUCK_RGBA = (1.0, 0.55, 0.0, 1.0)
HOME = "#33cc4d"  # the home region: green, translucent on the arena
HOME_RGBA = (0.2, 0.8, 0.3, 0.35)

#: the selectors that learn or draw (a fixed selector is drawn in its method's colour)
SELECTORS = {
    "ei": "#111111",           # black: the paper's subject
    "ei-nofuel": "#8c8c8c",    # grey
    "acim": "#1b9e77",         # teal green
    "acim-nofuel": "#66c2e0",  # light blue
    "rnd": "#8c564b",          # brown
    "aei": "#e377c2",          # pink: the aligned EI (beyond the paper)
    "aei-oracle": "#1f3a93",   # navy
}
_SPARE = ("#98df8a", "#bcbd22", "#17becf", "#ff7f0e", "#9edae5", "#c49c94")


def method_color(method: Method | int | str) -> str:
    """A method's figure colour (a code, a member or a label)."""
    m = Method.parse(method) if isinstance(method, str) else Method(method)
    return m.color


def selector_color(name: str) -> str:
    """A selector's figure colour: its method's when it is a fixed method, its own
    otherwise; a selector the table does not know (a plugin's) gets a stable spare."""
    try:
        return Method.parse(name).color
    except ValueError:
        pass
    if name in SELECTORS:
        return SELECTORS[name]
    return _SPARE[int(hashlib.sha256(name.encode()).hexdigest(), 16) % len(_SPARE)]


def rgba_css(rgba: tuple[float, float, float, float]) -> str:
    r, g, b, a = rgba
    return f"rgba({round(r * 255)},{round(g * 255)},{round(b * 255)},{a:g})"


def as_json() -> dict:
    """The palette for the web view: CSS colours of the states, methods and selectors."""
    return {"foraging": rgba_css(FORAGING_RGBA), "dead": rgba_css(DEAD_RGBA),
            "puck": rgba_css(PUCK_RGBA), "home": rgba_css(HOME_RGBA),
            "methods": {m.label: rgba_css(m.rgba) for m in Method},
            "selectors": {**SELECTORS, **{m.label: m.color for m in Method}}}

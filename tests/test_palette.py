"""One palette (issue 24, item 6): a method has one colour in the report, in Figure 2,
in the game's plots, on the arena markers and in the live view."""

from __future__ import annotations

import json

import matplotlib

matplotlib.use("Agg")
from matplotlib.colors import to_hex  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from ei_msgs_py import codecs, palette  # noqa: E402
from ei_msgs_py.records import Method  # noqa: E402

import test_analyze as ta  # noqa: E402


def _capture(monkeypatch) -> list:
    figs = []
    real = Figure.savefig

    def keep(self, *a, **k):
        figs.append(self)
        return real(self, *a, **k)

    monkeypatch.setattr(Figure, "savefig", keep)
    return figs


def test_a_fixed_selector_has_its_methods_colour():
    for m in Method:
        assert palette.selector_color(m.label) == m.color == palette.method_color(m)
    learning = {palette.selector_color(s) for s in ("ei", "ei-nofuel", "acim", "acim-nofuel", "rnd")}
    assert len(learning) == 5 and not learning & {m.color for m in Method}
    assert codecs.method_rgba(-1) == palette.FORAGING_RGBA


def test_figure_2_draws_each_selector_in_its_palette_colour(tmp_path, monkeypatch):
    figs = _capture(monkeypatch)
    rows = [(30, 38), (31, 39), (29, 37), (30, 38)]
    d = ta.write_table(tmp_path / "f", {("none", s, r): rows for s in ("ei", "noise", "repel", "acim")
                                        for r in (3, 5)})
    ta.analyze_dirs([d], d, command="x")
    colours = {}
    for fig in figs:
        for ax in fig.axes:
            for handle, label in zip(*ax.get_legend_handles_labels()):
                if label.startswith("ceiling"):  # the shaded band (the data reach 38 of 40)
                    colours["ceiling"] = to_hex(handle.get_facecolor())
                    continue
                line = handle[0] if isinstance(handle, tuple) else handle  # an errorbar's line
                colours[label] = to_hex(line.get_color())
    assert colours["Noise"] == Method.NOISE.color and colours["Repel"] == Method.REPEL.color
    assert colours["EI"] == palette.SELECTORS["ei"] and colours["ACIM"] == palette.SELECTORS["acim"]
    assert colours["ceiling"] not in {Method.NOISE.color, Method.REPEL.color}  # grey, no selector's


def test_game_plots_draw_methods_in_their_colour():
    from ei_sim.experiments.game.plots import _action_color

    assert _action_color("noise", 2) == Method.NOISE.color
    assert _action_color("a0", 2) == "C2"  # an action that is no method


def test_the_live_view_takes_the_palette():
    from importlib import resources

    cfg = palette.as_json()
    assert cfg["methods"]["noise"] == palette.rgba_css(Method.NOISE.rgba)
    assert json.loads(json.dumps(cfg)) == cfg
    web = resources.files("ei_sim.live") / "web"
    html = (web / "index.html").read_text()
    js = (web / "view.js").read_text()
    assert "#f2cc1a" not in html and "palette.methods" in js and "cfg.palette" in js


def _lab(hex_colour: str) -> tuple[float, float, float]:
    """CIE L*a*b* (D65) of an sRGB hex colour."""
    def linear(c):
        return ((c + 0.055) / 1.055) ** 2.4 if c > 0.04045 else c / 12.92

    r, g, b = (linear(int(hex_colour[i:i + 2], 16) / 255) for i in (1, 3, 5))
    x = (0.4124 * r + 0.3576 * g + 0.1805 * b) / 0.95047
    y = 0.2126 * r + 0.7152 * g + 0.0722 * b
    z = (0.0193 * r + 0.1192 * g + 0.9505 * b) / 1.08883

    def f(t):
        return t ** (1 / 3) if t > 0.008856 else 7.787 * t + 16 / 116

    return 116 * f(y) - 16, 500 * (f(x) - f(y)), 200 * (f(y) - f(z))


def test_every_shipped_selector_has_a_colour_no_other_is_close_to():
    """Every selector the registry ships is drawn in a colour of its own, at least a
    CIE76 distance of 25 from every other's (about what tells two thin lines apart at a
    glance): the aligned EI once fell to a hashed spare 19 from ei-nofuel's grey and 27
    from RND's brown."""
    import itertools
    import math

    from ei_coordination.selectors import registry

    shipped = list(registry.names())
    assert {"aei", "aei-oracle", "ei", "rnd"} <= set(shipped)
    colours = {n: palette.selector_color(n) for n in shipped}
    assert len(set(colours.values())) == len(colours)
    assert not set(palette._SPARE) & set(colours.values())  # a plugin's spare is no one's
    for (a, ca), (b, cb) in itertools.combinations(colours.items(), 2):
        assert math.dist(_lab(ca), _lab(cb)) >= 25, (a, ca, b, cb)

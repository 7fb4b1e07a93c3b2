"""Pictures that do not mislead (issue 24, item 9): no flat ``fuel.png`` for a run
without costs (the report's index says why), no empty C panel in ``assumption1_halves``,
legends beside the axes rather than over the data in ``methods.png``, ``ei_q.png`` and
``method_share.png``, Figure 2's panels in a 2 x 2 grid; and ``report``'s ``index.html``
(item 13) listing every picture it wrote."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from support.bagmaker import make_bag, small_config  # noqa: E402

from ei_sim.bags import plots  # noqa: E402
from ei_sim.bags.summary import read_run  # noqa: E402


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    d = tmp_path_factory.mktemp("bags")
    out = {}
    for cost in ("none", "known"):
        make_bag(d / f"{cost}.mcap", small_config(robots=5, duration_s=30.0, cost=cost), seed=1)
        out[cost] = read_run(d / f"{cost}.mcap")
    return out


def test_no_flat_fuel_plot_without_costs_and_an_index(runs, tmp_path):
    for cost, run in runs.items():
        out = tmp_path / cost
        (out).mkdir()
        (out / "fuel.png").write_bytes(b"stale")  # an earlier report's
        written = plots.write_all(run, out)
        names = sorted(p.name for p in written)
        index = (out / "index.html").read_text()
        listed = re.findall(r'<img src="([^"]+)"', index)
        assert sorted(listed) == names == sorted(p.name for p in out.glob("*.png"))
        if cost == "none":
            assert "fuel.png" not in names and not (out / "fuel.png").exists()
            assert "No fuel.png: the run has no costs" in index
        else:
            assert "fuel.png" in names and "No fuel.png" not in index


def _capture(monkeypatch, module, attr="_save"):
    figs = []
    original = getattr(module, attr)

    def keep(*args):
        fig = next(a for a in args if hasattr(a, "canvas"))
        fig.canvas.draw()
        figs.append(fig)
        return original(*args)

    monkeypatch.setattr(module, attr, keep)
    return figs


def _overlap(a, b) -> float:
    w = min(a.x1, b.x1) - max(a.x0, b.x0)
    h = min(a.y1, b.y1) - max(a.y0, b.y0)
    return max(w, 0) * max(h, 0)


def test_legends_cover_no_data(runs, tmp_path, monkeypatch):
    figs = _capture(monkeypatch, plots)
    run = runs["known"]
    plots.plot_methods(run, tmp_path / "methods.png")
    plots.plot_ei_q(run, tmp_path / "ei_q.png")
    plots.plot_method_share(run, tmp_path / "method_share.png")
    checked = 0
    for fig in figs:
        renderer = fig._get_renderer()
        fig_box = fig.bbox
        for ax in fig.axes:
            legend = ax.get_legend()
            if legend is None:
                continue
            box = legend.get_window_extent(renderer)
            for other in fig.axes:
                assert _overlap(box, other.get_window_extent(renderer)) == 0
            assert box.x0 >= fig_box.x0 - 1 and box.x1 <= fig_box.x1 + 1  # not cut off
            checked += 1
    assert checked >= 3


def test_halves_without_costs_draw_no_c_panel(tmp_path, monkeypatch):
    from ei_sim.experiments.game import plots as gp
    from ei_sim.experiments.game.empirical import Estimate, HalvesDrift
    from ei_msgs_py.records import Method

    figs = _capture(monkeypatch, gp)

    def drift(c: float) -> list:
        rows = []
        for m in Method:
            for q, v in (("i_active", 2.0), ("i_passive", 1.0), ("c", c), ("ei", 0.5)):
                e = Estimate(v, v - 0.1, v + 0.1, 0.2, 10)
                rows.append(HalvesDrift(m, q, e, e, 0.0, -0.1, 0.1, 0.0, 1.0))
        return rows

    gp.plot_halves(drift(0.0), tmp_path / "none.png")
    gp.plot_halves(drift(3.0), tmp_path / "known.png")
    none, known = figs
    titles = lambda f: [ax.get_title() for ax in f.axes if ax.get_visible()]  # noqa: E731
    assert "C" not in titles(none) and len(titles(none)) == 3
    assert "C: 0 in every event, not drawn" in none._suptitle.get_text()
    assert "C" in titles(known) and len(titles(known)) == 4


def test_figure_2_is_a_two_by_two_grid(tmp_path):
    import matplotlib.image as mpimg

    from ei_sim.experiments import analyze

    cps = ["150", "300", "600", "1200"]
    groups = {}
    rng = np.random.default_rng(0)
    for sel in ("ei", "repel"):
        for r in (3, 9, 15):
            groups[("known", sel, r)] = [
                {f"{analyze.DELIVERED}{cp}": str(float(rng.integers(1, 30))) for cp in cps}
                for _ in range(10)]
    path = tmp_path / "fig2.png"
    analyze.plot_panel(groups, "known", cps, path)
    h, w = mpimg.imread(path).shape[:2]
    assert w / h < 1.5, (w, h)  # four panels in a row were 5.2 : 1
    assert w <= 1200

"""Pictures and animation of a recorded run (matplotlib, Agg backend).

Rendering only: everything drawn here comes from a :class:`~ei_sim.bags.summary.BagRun`
(the bag read once).  Kept apart from :mod:`ei_sim.bags.summary` so that reading a bag and
computing its summary never imports matplotlib; ``ei-forage report`` imports this module
only when it writes pictures.

Colours are each method's ``Method.color``, after its arena marker (``Method.rgba``:
foraging blue, Noise yellow, Aggression red, Repel purple), darkened where a pale colour
would vanish on white.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

from ei_msgs_py import palette
from ei_msgs_py.records import Method

from ei_sim.bags.summary import BagRun, fuel_at, method_at, method_share, method_timeline, q_timeline

__all__ = ["write_all", "plot_deliveries", "plot_methods", "plot_ei_q",
           "plot_method_share", "plot_fuel", "plot_arena", "animate", "snapshot_ticks"]

FORAGING_COLOR = palette.FORAGING  # the project's one palette (ei_msgs_py.palette)
DEAD_COLOR = palette.DEAD
PUCK_COLOR = palette.PUCK
HOME_COLOR = palette.HOME
DPI = 110


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _finish_over_time(fig, ax, path: Path, end: float, ylabel: str, title: str) -> Path:
    """A quantity against sim time, from 0 to ``end``: axes, labels, grid, saved."""
    ax.set_xlim(0, end)
    ax.set_ylim(bottom=0)
    ax.set_xlabel("sim time (s)")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    _pyplot().close(fig)
    return path


def _end_s(run: BagRun) -> float:
    return max(run.last_tick, 1) * run.dt


def _title(run: BagRun, what: str) -> str:
    seed = "?" if run.seed is None else run.seed
    cut = ", truncated bag" if run.truncation is not None else ""
    if not cut and run.config_known and not run.complete:
        cut = f", cut short at {max(run.last_tick, 0) * run.dt:g} s"
    return f"{what}: {run.n_robots} robots, selector {run.config.selector}, seed {seed}{cut}"


# ------------------------------------------------------------------ plots


def plot_deliveries(run: BagRun, path: Path) -> Path:
    """Cumulative pucks delivered against sim time, checkpoints marked."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    t = np.array(sorted(run.delivery_ticks), dtype=float) * run.dt
    end = _end_s(run)
    xs = np.concatenate([[0.0], t, [end]])
    ys = np.concatenate([[0], np.arange(1, t.size + 1), [t.size]])
    ax.step(xs, ys, where="post", color=FORAGING_COLOR, lw=2)
    for label, tick in run.config.checkpoint_ticks().items():
        if tick * run.dt <= end:
            ax.axvline(tick * run.dt, color="0.6", ls="--", lw=1)
            ax.text(tick * run.dt, 0.02, f" {label} s", transform=ax.get_xaxis_transform(),
                    color="0.4", fontsize=8)
    return _finish_over_time(fig, ax, path, end, "pucks delivered (cumulative count)",
                             _title(run, f"{t.size} deliveries"))


def _method_legend(ax, extra: Sequence[tuple[str, str]] = ()) -> None:
    from matplotlib.patches import Patch

    handles = [Patch(color=m.color, label=m.label) for m in Method]
    handles += [Patch(color=c, label=name) for name, c in extra]
    _outside(ax, handles=handles)


def _outside(ax, **kwargs) -> None:
    """The axes' legend to the right of them, where it covers no data."""
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
              **kwargs)


def plot_methods(run: BagRun, path: Path) -> Path:
    """Each robot's coordination events: a bar per event, from its start to the end of
    its active interval, coloured by the method the robot chose."""
    plt = _pyplot()
    n = run.n_robots
    fig, ax = plt.subplots(figsize=(9, max(3.0, 0.6 + 0.16 * n)))
    timeline = method_timeline(run)
    min_w = _end_s(run) / 600  # keep one-tick events visible
    for robot, evs in timeline.items():
        for m in Method:
            bars = [(s, max(e - s, min_w)) for s, e, mm in evs if mm == m]
            if bars:
                ax.broken_barh(bars, (robot - 0.4, 0.8), facecolors=m.color)
    ax.set_xlim(0, _end_s(run))
    ax.set_ylim(-0.6, n - 0.4)
    if n <= 40:
        ax.set_yticks(range(n))
        ax.tick_params(axis="y", labelsize=6 if n > 15 else 8)
    ax.invert_yaxis()
    ax.set_xlabel("sim time (s)")
    ax.set_ylabel("robot id")
    ax.set_title(_title(run, f"method choices ({len(run.events)} conflicts)"), fontsize=10)
    _method_legend(ax)
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def plot_ei_q(run: BagRun, path: Path) -> Path:
    """Top: each conflict event's EI at its start time, per method, with a running mean.
    Bottom: the population mean of each Q-value (EI selectors only), held between
    updates."""
    plt = _pyplot()
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for m in Method:
        evs = [e for e in run.events if e.method == m and math.isfinite(e.ei)]
        if not evs:
            continue
        t = np.array([e.start_tick for e in evs]) * run.dt
        ei = np.array([e.ei for e in evs])
        ax1.scatter(t, ei, s=14, color=m.color, alpha=0.6, lw=0)
        ax1.plot(t, np.cumsum(ei) / np.arange(1, ei.size + 1), color=m.color, lw=2,
                 label=f"{m.label} (n={ei.size}, running mean)")
    ax1.set_ylabel("EI per event (lower is better)\n(ACC = active interval + cost,\nper second of event)")
    ax1.set_ylim(bottom=0)
    ax1.grid(alpha=0.3)
    if ax1.get_legend_handles_labels()[0]:
        _outside(ax1)
    ax1.set_title(_title(run, "Effectiveness Index and Q-values"), fontsize=10)
    q = q_timeline(run)
    if q:
        for name, (t, v) in q.items():
            try:
                color = Method.parse(name).color
            except ValueError:
                color = "0.3"
            ax2.step(t, v, where="post", color=color, lw=2, label=f"Q({name})")
        _outside(ax2)
    else:
        ax2.text(0.5, 0.5, f"selector {run.config.selector!r} keeps no Q-values",
                 ha="center", va="center", transform=ax2.transAxes, color="0.4")
    ax2.set_ylabel(f"Q-value, mean over all {run.n_robots} robots\n(reward = -EI; a robot "
                   "learns when\nits event closes, at its next conflict)", fontsize=8)
    ax2.set_xlabel("sim time (s)")
    ax2.set_xlim(0, _end_s(run))
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


def plot_method_share(run: BagRun, path: Path) -> Path:
    """Stacked shares of the methods in the population: at each time, the fraction of
    all the robots whose latest choice is each method, and of those that have not chosen
    yet (grey), so the bands sum to 1."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    t, shares = method_share(run, bins=min(400, max(20, run.last_tick // 10)), every_robot=True)
    ys = [np.nan_to_num(shares[m]) for m in Method]
    if any(y.any() for y in ys):
        ax.stackplot(t, *ys, shares[None], colors=[m.color for m in Method] + ["0.85"],
                     labels=[m.label for m in Method] + ["no choice yet"], alpha=0.85, step="post")
        _outside(ax)
    else:
        ax.text(0.5, 0.5, "no conflict events in the bag", ha="center", va="center",
                transform=ax.transAxes, color="0.4")
    ax.set_xlim(0, _end_s(run))
    ax.set_ylim(0, 1)
    ax.set_xlabel("sim time (s)")
    ax.set_ylabel(f"share of all {run.n_robots} robots by latest\nmethod choice (fraction, 0-1)")
    ax.set_title(_title(run, "method mix of the population"), fontsize=10)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)


#: up to this many robots, fuel.png names each robot's line; above, one grey entry
FUEL_LEGEND_ROBOTS = 12


def plot_fuel(run: BagRun, path: Path) -> Path:
    """Each robot's fuel gauge against sim time (the observation's reading)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    named = run.n_robots <= FUEL_LEGEND_ROBOTS  # a legend entry a robot, or one for all
    for i in range(run.n_robots):
        if run.fuel[i].size:
            label = f"robot {i}" if named else ("each robot" if i == 0 else None)
            ax.plot(run.fuel_ticks[i] * run.dt, run.fuel[i], lw=1, alpha=0.7,
                    color=None if named else "0.5", label=label)
    if ax.get_legend_handles_labels()[0]:
        _outside(ax)
    return _finish_over_time(fig, ax, path, _end_s(run), "fuel gauge (fuel units)",
                             _title(run, f"fuel, cost scenario {run.cost or 'unknown'}"))


# ------------------------------------------------------------------ arena


class _Arena:
    """The artists of one arena view, updatable frame by frame (snapshots, animation)."""

    def __init__(self, ax, run: BagRun):
        from matplotlib.collections import EllipseCollection, LineCollection
        from matplotlib.patches import Circle, Rectangle

        self.run = run
        w = run.config.world
        s = w.arena_size
        ax.add_patch(Rectangle((0, 0), s, s, fill=False, lw=2, ec="0.4"))
        for home in w.homes():
            ax.add_patch(Circle(home, w.home_radius, color=HOME_COLOR, alpha=0.35, lw=0))
            ax.text(*home, "home", ha="center", va="center", fontsize=7, color="0.25")
        d = 2 * w.robot_radius
        n = run.n_robots
        self.robots = EllipseCollection(np.full(n, d), np.full(n, d), np.zeros(n), units="xy",
                                        offsets=np.zeros((n, 2)), offset_transform=ax.transData,
                                        edgecolors="k", linewidths=0.6)
        ax.add_collection(self.robots)
        self.noses = LineCollection([], colors="k", linewidths=1.2)
        ax.add_collection(self.noses)
        self.pucks = ax.scatter([], [], s=14, c=PUCK_COLOR, edgecolors="none", zorder=3)
        self.carried = ax.scatter([], [], s=14, c=PUCK_COLOR, edgecolors="k", linewidths=0.8,
                                  zorder=4)
        pad = 0.1
        ax.set_xlim(-pad, s + pad)
        ax.set_ylim(-pad, s + pad)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        self.title = ax.set_title("", fontsize=10)
        self._radius = w.robot_radius
        self._robot_ticks = run.tick_of(run.robots.stamps_ns)
        self._puck_ticks = run.tick_of(run.pucks.stamps_ns)

    def draw(self, tick: int) -> list:
        run = self.run
        ri = max(0, int(np.searchsorted(self._robot_ticks, tick, side="right")) - 1)
        pi = max(0, int(np.searchsorted(self._puck_ticks, tick, side="right")) - 1)
        artists = [self.robots, self.noses, self.pucks, self.carried, self.title]
        if run.robots.poses.shape[0]:
            p = run.robots.poses[ri]
            xy = p[:, :2]
            yaw = 2.0 * np.arctan2(p[:, 5], p[:, 6])
            methods = method_at(run, tick)
            fuel = fuel_at(run, tick)
            colors = [Method(m).color if m >= 0 else FORAGING_COLOR for m in methods]
            limited = run.cost not in (None, "none")
            for i in range(len(colors)):
                if limited and fuel[i] <= 0.0:
                    colors[i] = DEAD_COLOR
            self.robots.set_offsets(xy)
            self.robots.set_facecolor(colors)
            nose = xy + self._radius * np.column_stack([np.cos(yaw), np.sin(yaw)])
            self.noses.set_segments(np.stack([xy, nose], axis=1))
        delivered = 0
        if run.pucks.poses.shape[0]:
            q = run.pucks.poses[pi]
            state = q[:, 2]
            self.pucks.set_offsets(q[state == 0.0, :2].reshape(-1, 2))
            self.carried.set_offsets(q[state == 1.0, :2].reshape(-1, 2))
            delivered = int((state == 2.0).sum())
        shown = self._robot_ticks[ri] if self._robot_ticks.size else tick
        self.title.set_text(f"t = {shown * run.dt:.1f} s: {delivered} pucks delivered")
        return artists


def _arena_legend(ax) -> None:
    from matplotlib.lines import Line2D

    def dot(color, label, edge="k", size=9):
        return Line2D([], [], marker="o", ls="", mfc=color, mec=edge, ms=size, label=label)

    handles = [dot(FORAGING_COLOR, "robot, foraging")]
    handles += [dot(m.color, f"robot, {m.label}") for m in Method]
    handles += [dot(DEAD_COLOR, "robot, out of fuel"), dot(PUCK_COLOR, "puck", "none", 5),
                dot(PUCK_COLOR, "puck, carried", "k", 5)]
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0),
              borderaxespad=0.0)


def plot_arena(run: BagRun, tick: int, path: Path) -> Path:
    """The arena at ``tick``: walls, home, robots coloured by method, free and carried
    pucks (delivered pucks have left the arena)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.6, 4.8))
    _Arena(ax, run).draw(tick)
    _arena_legend(ax)
    fig.tight_layout()
    return _save(fig, path)


def snapshot_ticks(run: BagRun, times_s: Sequence[float] | None) -> list[int]:
    """Ticks of the requested snapshot times (default: start, middle, end), clamped to
    what the bag holds."""
    last = max(run.last_tick, 0)
    if not times_s:
        return sorted({0, last // 2, last})
    return sorted({min(max(int(round(t / run.dt)), 0), last) for t in times_s})


def has_costs(run: BagRun) -> bool:
    """Whether the run's fuel gauge can move (a cost scenario other than none, or a gauge
    that did move): without, ``fuel.png`` would be a flat line."""
    if run.cost not in (None, "none"):
        return True
    return any(f.size and np.ptp(f) > 0 for f in run.fuel)


def write_all(run: BagRun, out: Path, snapshot_s: Sequence[float] | None = None) -> list[Path]:
    """Every picture of the report into ``out``, and ``index.html`` listing them;
    returns the pictures written.  No ``fuel.png`` for a run without costs (the index
    says so)."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [plot_deliveries(run, out / "deliveries.png"),
             plot_methods(run, out / "methods.png"),
             plot_ei_q(run, out / "ei_q.png"),
             plot_method_share(run, out / "method_share.png")]
    notes = []
    if has_costs(run):
        paths.append(plot_fuel(run, out / "fuel.png"))
    else:
        (out / "fuel.png").unlink(missing_ok=True)  # a flat line from an earlier report
        notes.append("No fuel.png: the run has no costs (cost scenario none), its fuel gauge never moves.")
    for tick in snapshot_ticks(run, snapshot_s):
        paths.append(plot_arena(run, tick, out / f"arena_{tick * run.dt:g}s.png"))
    write_index(run, out, paths, notes)
    return paths


_CAPTIONS = {"deliveries": "pucks delivered over sim time",
             "methods": "each robot's coordination events, by method",
             "ei_q": "each event's Effectiveness Index; the Q-values",
             "method_share": "the population's method mix over time",
             "fuel": "each robot's fuel gauge"}


def write_index(run: BagRun, out: Path, pictures: Sequence[Path], notes: Sequence[str] = ()) -> Path:
    """``index.html`` in the report folder: every picture with a caption, and the notes."""
    import html

    rows = []
    for p in pictures:
        stem = Path(p).stem
        caption = (f"the arena at {stem.removeprefix('arena_')}" if stem.startswith("arena_")
                   else _CAPTIONS.get(stem, stem))
        rows.append(f'<figure><img src="{html.escape(Path(p).name)}" alt="{html.escape(caption)}">'
                    f"<figcaption>{html.escape(Path(p).name)}: {html.escape(caption)}</figcaption></figure>")
    title = html.escape(_title(run, "report"))
    body = "\n".join([f"<h1>{title}</h1>", '<p><a href="summary.json">summary.json</a></p>',
                      *[f"<p>{html.escape(n)}</p>" for n in notes], *rows])
    page = ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{title}</title><style>img {{ max-width: 100%; }} figure {{ margin: 1em 0; }}"
            f"</style></head>\n<body>\n{body}\n</body></html>\n")
    path = out / "index.html"
    path.write_text(page, encoding="utf-8")
    return path


# ------------------------------------------------------------------ animation


def animate(run: BagRun, path: Path, *, fps: int = 10, every: int | None = None,
            max_frames: int = 200, dpi: int = 80,
            on_frame: Callable[[], None] | None = None) -> tuple[Path, int]:
    """Render the arena from the recorded poses as a GIF (Pillow) or MP4 (ffmpeg).

    One frame every ``every`` ticks (default: as many ticks as keep the frame count at
    or under ``max_frames``), so a 20-minute run does not become 12,000 frames.
    Returns (path, frames written).
    """
    from matplotlib import animation

    plt = _pyplot()
    last = max(run.last_tick, 0)
    if every is None:
        every = max(1, math.ceil((last + 1) / max_frames))
    ticks = list(range(0, last + 1, every))
    if ticks[-1] != last:
        ticks.append(last)
    suffix = path.suffix.lower()
    if suffix == ".gif":
        writer = animation.PillowWriter(fps=fps)
    elif suffix in (".mp4", ".m4v", ".mov"):
        if not animation.writers.is_available("ffmpeg"):
            raise RuntimeError(f"writing {suffix} needs ffmpeg on PATH; write a .gif instead")
        writer = animation.FFMpegWriter(fps=fps)
    else:
        raise RuntimeError(f"unknown animation format {suffix or '(none)'!r}; use .gif or .mp4")
    fig, ax = plt.subplots(figsize=(6.6, 4.8))
    arena = _Arena(ax, run)
    _arena_legend(ax)
    arena.draw(ticks[-1])  # lay out with a real title (the longest one: most deliveries)
    fig.tight_layout()
    try:
        with writer.saving(fig, str(path), dpi):
            for tick in ticks:
                arena.draw(tick)
                writer.grab_frame()
                if on_frame is not None:  # report --animate's progress bar
                    on_frame()
    finally:
        plt.close(fig)
    return path, len(ticks)

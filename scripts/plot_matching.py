#!/usr/bin/env python3
"""Regenerate docs/figures/matching_pennies.png, and measure the matching tolerances.

    python scripts/plot_matching.py                 # the figure (default output path)
    python scripts/plot_matching.py --measure 50    # seed statistics quoted in docs/game.md

The figure shows two populations of stateless Q-learners (the paper's update, epsilon-
greedy) randomly matched to play matching pennies: with the `ei-forage game` defaults the
populations cycle almost between all-heads and all-tails while their time average sits
at the mixed equilibrium 1/2; with noisier payoffs and a faster learning rate the agents'
Q-values differ more and the cycle is damped.

``--measure N`` runs N seeds (100 .. 100+N-1, disjoint from the seeds the tests use) of
each game the tests check and prints the distance of the time-averaged shares to the
equilibrium; the test tolerances are derived from these numbers (see docs/game.md).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]

from ei_sim.experiments.game import empirical as emp  # noqa: E402
from ei_sim.experiments.game import matrix as gm  # noqa: E402
from ei_sim.experiments.game import matching as mt  # noqa: E402

MATCHING_PENNIES = gm.MatrixGame([[1, -1], [-1, 1]], [[-1, 1], [1, -1]],
                                 ("heads", "tails"), ("heads", "tails"))
#: The CLI's default noise for a user matrix: 5% of the payoff range (2 here).
MP_NOISE = 0.1


def example_empirical_game() -> tuple[gm.MatrixGame, tuple[np.ndarray, np.ndarray]]:
    """The empirical game of a synthetic trial with a mixed equilibrium (as in the tests)."""
    lines = [json.dumps(e) for e in emp.synthetic_events(
        emp.EXAMPLE_MIXED_EI_TABLE, n_robots=12, n_rounds=300, seed=1)]
    eg = emp.build_empirical([emp.parse_events(lines, "synthetic")])
    sd = eg.payoff_sd()
    return eg.ei_game(), (sd, sd.T)


def _running_mean(x: np.ndarray) -> np.ndarray:
    return np.cumsum(x) / np.arange(1, x.size + 1)


def figure(path: Path, seed: int) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    es = gm.equilibria(MATCHING_PENNIES)
    cases = [("CLI defaults", mt.MatchingParams(noise_sd=MP_NOISE)),
             ("noisier payoffs, faster learning", mt.MatchingParams(noise_sd=1.0, rho=0.1))]
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), gridspec_kw={"width_ratios": [2.3, 1]})
    for row, (name, params) in enumerate(cases):
        res = mt.run_two_population(MATCHING_PENNIES, params, seed)
        comp = mt.compare(res, es)
        t = np.arange(1, params.rounds + 1)
        start = int(round(params.rounds * (1 - params.average_fraction)))
        ax = axes[row, 0]
        for k, (lab, sh) in enumerate((("row population", res.row_shares[:, 0]),
                                       ("column population", res.col_shares[:, 0]))):
            ax.plot(t, sh, lw=0.35, alpha=0.45, color=f"C{k}")
            ax.plot(t[start:], _running_mean(sh[start:]), lw=2.2, color=f"C{k}",
                    label=f"{lab}: time average {sh[start:].mean():.3f}")
        ax.axhline(0.5, color="k", ls="--", lw=1, label="mixed equilibrium 1/2")
        ax.axvline(start, color="0.5", ls=":", lw=0.8)
        ax.set_ylim(-0.02, 1.02)
        ax.set_ylabel("share playing heads")
        ax.set_title(f"{name}: M={params.population} per role, rho={params.rho}, "
                     f"beta={params.beta}, payoff noise sd={params.noise_sd}; distance "
                     f"{comp.distance:.3f}, sd of shares {comp.fluctuation:.2f}", fontsize=8.5)
        ax.legend(fontsize=8, loc="lower right")
        ph = axes[row, 1]
        ph.plot(res.row_shares[start:, 0], res.col_shares[start:, 0], lw=0.3, alpha=0.6)
        ph.plot([comp.row_average[0]], [comp.col_average[0]], "o", color="C3",
                label="time average")
        ph.plot([0.5], [0.5], "kx", ms=10, label="equilibrium")
        ph.set_xlim(0, 1)
        ph.set_ylim(0, 1)
        ph.set_xlabel("row share heads")
        ph.set_ylabel("column share heads")
        ph.set_title("population state, last half", fontsize=8.5)
        ph.legend(fontsize=8, loc="upper right")
    axes[1, 0].set_xlabel("round (every agent matched once)")
    fig.suptitle("Matching pennies under anonymous random matching of stateless Q-learners "
                 f"(seed {seed})", fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _stats(name: str, game: gm.MatrixGame, params: mt.MatchingParams, seeds, noise=None) -> None:
    es = gm.equilibria(game)
    comps = mt.run_seeds(game, es, params, seeds, noise)
    d = np.array([c.distance for c in comps])
    fl = np.array([c.fluctuation for c in comps])
    avg = np.mean([c.row_average for c in comps], axis=0)
    print(f"{name}: rho={params.rho} beta={params.beta} rounds={params.rounds} "
          f"n={len(d)}: distance mean {d.mean():.4f} sd {d.std(ddof=1) if d.size > 1 else 0:.4f} "
          f"max {d.max():.4f}; share sd {fl.mean():.3f}; mean shares {np.round(avg, 3).tolist()}; "
          f"floor {comps[0].floor:.4f}", flush=True)


def measure(n: int) -> None:
    seeds = list(range(100, 100 + n))
    base = mt.MatchingParams()
    _stats("matching pennies", MATCHING_PENNIES, replace(base, noise_sd=MP_NOISE), seeds)
    game, noise = example_empirical_game()
    _stats("empirical mixed game", game, base, seeds, noise)
    few = seeds[:max(2, n // 10)]
    for rho in (0.1, 0.03, 0.003):
        rounds = base.rounds if rho >= 0.01 else 30000
        _stats("empirical mixed game", game, replace(base, rho=rho, rounds=rounds), few, noise)
    for beta in (0.0, 0.1, 0.3):
        _stats("empirical mixed game", game, replace(base, beta=beta), few, noise)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=REPO / "docs" / "figures" / "matching_pennies.png")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--measure", type=int, metavar="N", default=0,
                    help="print tolerance statistics over N seeds instead of plotting")
    args = ap.parse_args(argv)
    if args.measure:
        measure(args.measure)
    else:
        print(figure(args.out, args.seed))
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""``ei-forage game``: the Section V analysis of a run, or of a matrix a user gives.

``ei-forage game EVENTS [EVENTS ...]`` estimates the conflict game from event telemetry
(:mod:`ei_sim.experiments.game.empirical`), lists its Nash equilibria
(:mod:`ei_sim.experiments.game.matrix`), runs the anonymous-matching population
(:mod:`ei_sim.experiments.game.matching`) on it, and checks Assumption 1; ``ei-forage
game --matrix FILE`` does the game, equilibria and matching parts for a user's matrix.
The main CLI registers the subcommand with :func:`add_arguments` and :func:`run`;
``python -m ei_sim.cli.game`` also works.

Bad input (unreadable or malformed file, non-rectangular or non-numeric matrix, events
without paired conflicts, bad parameters) prints one line on stderr and returns 2.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from dataclasses import replace
from pathlib import Path
from typing import Sequence

import numpy as np
from ei_sim.experiments.game import empirical as emp
from ei_sim.experiments.game import matching as mt
from ei_sim.experiments.game import matrix as gm

EXIT_BAD_INPUT = 2


class _BadInput(ValueError):
    """A parameter or flag combination that cannot be analysed."""


# ---------------------------------------------------------------------- arguments


def _float_list(text: str) -> list[float]:
    text = text.strip()
    if text.lower() in ("", "none"):
        return []
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected comma-separated numbers, got {text!r}")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``game`` subcommand's flags (defaults documented in docs/game.md)."""
    d = mt.MatchingParams()
    parser.add_argument("events", nargs="*", metavar="EVENTS",
                        help="events files (JSON lines from `ei-forage sim --events`), one "
                             "per trial; pairs are pooled for the game, files are compared "
                             "by group size for Assumption 1")
    parser.add_argument("--matrix", metavar="FILE",
                        help='analyse a given game instead: JSON {"row": [[...]], "col": '
                             '[[...]]} or CSV (row matrix, blank line, column matrix)')
    parser.add_argument("--out", metavar="DIR", help="write plots (PNG) into this directory")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    g = parser.add_argument_group("empirical game")
    g.add_argument("--dt", type=float, default=0.1, help="seconds per tick (default 0.1)")
    g.add_argument("--pair-tol", type=int, default=5,
                   help="max start-tick difference of the two events of a conflict (default 5)")
    g.add_argument("--min-count", type=int, default=1,
                   help="events a cell needs for its method to stay in the game (default 1)")
    g.add_argument("--group-size", type=int, nargs="+", metavar="N",
                   help="group size of each events file (default: distinct robot ids seen)")
    g.add_argument("--split", type=float, default=0.5,
                   help="fraction of the trial that is the 'early' part (default 0.5)")
    g.add_argument("--total-time", type=float, default=None,
                   help="task time T in seconds for Tables I/II (default: the longest trial)")
    g.add_argument("--gain-rate", type=float, default=1.0,
                   help="linear gain per second of passive time (default 1)")
    g.add_argument("--cost-weight", type=float, default=None,
                   help="gain units per unit of C (default: the gain rate, for which eq. (5) "
                        "is exactly proportional to 1 - EI)")
    g.add_argument("--solver", choices=gm.METHODS, default="both",
                   help="nashpy algorithm: support or vertex enumeration, or both (default: "
                        "the union, each candidate re-verified)")
    m = parser.add_argument_group("anonymous matching")
    m.add_argument("--population", type=int, default=d.population,
                   help=f"agents per population (default {d.population})")
    m.add_argument("--rounds", type=int, default=d.rounds, help=f"rounds (default {d.rounds})")
    m.add_argument("--rho", type=float, default=d.rho, help=f"learning rate (default {d.rho})")
    m.add_argument("--gamma", type=float, default=d.gamma,
                   help=f"the paper's discount on Q (default {d.gamma})")
    m.add_argument("--beta", type=float, default=d.beta,
                   help=f"exploration rate (default {d.beta})")
    m.add_argument("--noise-sd", type=float, default=None,
                   help="payoff noise sd (default: each cell's EI sd for events, 5%% of the "
                        "payoff range for --matrix)")
    m.add_argument("--matching", choices=("auto", "one", "two"), default="auto",
                   help="one population (symmetric games) or two (row/column roles); "
                        "default auto")
    m.add_argument("--average-fraction", type=float, default=d.average_fraction,
                   help="last part of the run averaged (default 0.5)")
    m.add_argument("--seed", type=int, default=0, help="root seed (default 0)")
    m.add_argument("--sweep-betas", type=_float_list, default=[0.0, 0.02, 0.1, 0.3],
                   help="exploration rates for the sweep, comma-separated, or 'none' "
                        "(default 0,0.02,0.1,0.3)")
    m.add_argument("--sweep-seeds", type=int, default=2, help="seeds per sweep point (default 2)")


# ---------------------------------------------------------------------- analysis


def _params(args: argparse.Namespace) -> mt.MatchingParams:
    return mt.MatchingParams(population=args.population, rounds=args.rounds, rho=args.rho,
                             gamma=args.gamma, beta=args.beta,
                             noise_sd=0.0 if args.noise_sd is None else args.noise_sd,
                             average_fraction=args.average_fraction)


def _equilibria_json(es: gm.EquilibriumSet) -> tuple[list[dict], list[int]]:
    """Equilibria as JSON, each marked Hicks-optimal (largest payoff sum) or not, and
    symmetric or not (only symmetric ones are reachable by a single population)."""
    hicks = gm.hicks_optimal(es)
    out = []
    for i, e in enumerate(es):
        d = e.to_json()
        d["hicks_optimal"] = i in hicks
        d["symmetric"] = e.is_symmetric
        out.append(d)
    return out, hicks


def _hicks_symmetric(es: gm.EquilibriumSet) -> list[int]:
    """Hicks-optimal among the symmetric equilibria (indices into the full list)."""
    sym = [i for i, e in enumerate(es) if e.is_symmetric]
    best = gm.hicks_optimal([es[i] for i in sym])
    return [sym[k] for k in best]


def _matching_part(game: gm.MatrixGame, es: gm.EquilibriumSet, params: mt.MatchingParams,
                   noise, args: argparse.Namespace) -> tuple[dict, mt.MatchingResult, list]:
    """Run the population once (seed) and sweep beta; return the JSON part and data."""
    if not 1 <= args.sweep_seeds <= 100:
        raise _BadInput(f"--sweep-seeds must be in [1, 100], got {args.sweep_seeds}")
    if len(args.sweep_betas) > 20:
        raise _BadInput(f"--sweep-betas: at most 20 values, got {len(args.sweep_betas)}")
    for b in args.sweep_betas:
        if not 0.0 <= b <= 1.0:
            raise _BadInput(f"--sweep-betas values must be in [0, 1], got {b}")
    runs = 1 + len(args.sweep_betas) * args.sweep_seeds
    if runs * params.population * params.rounds > mt.MAX_AGENT_ROUNDS:
        raise _BadInput(f"{runs} matching runs of {params.population} agents x {params.rounds} "
                        f"rounds exceed {mt.MAX_AGENT_ROUNDS:.0e} agent-rounds in all (about "
                        "12 s); lower --rounds, --population, --sweep-seeds or --sweep-betas")
    result = mt.run_matching(game, params, args.seed, noise, args.matching)
    comp = mt.compare(result, es)
    seeds = [args.seed + 1 + k for k in range(args.sweep_seeds)]
    sweep = mt.exploration_sweep(game, es, params, args.sweep_betas, seeds, noise, args.matching)
    part = {
        "mode": result.mode,
        "params": dict(params.__dict__),
        "seed": args.seed,
        "comparison": comp.to_json(),
        "final_greedy_shares": _greedy_shares(result),
        "exploration_sweep": [r.to_json() for r in sweep],
        "sweep_seeds": seeds,
        "comparable_equilibria": mt.comparable_equilibria(result.mode, list(es)),
    }
    return part, result, sweep


def _greedy_shares(result: mt.MatchingResult) -> dict:
    def share(q: np.ndarray) -> list[float]:
        return (np.bincount(np.argmax(q, axis=1), minlength=q.shape[1]) / q.shape[0]).tolist()
    return {"row": share(result.q_row), "col": share(result.q_col)}


def analyse_matrix(game: gm.MatrixGame, args: argparse.Namespace) -> tuple[dict, dict]:
    """Equilibria and matching of a user's game.  Returns (report, plot data)."""
    es = gm.equilibria(game, args.solver)
    eq_json, hicks = _equilibria_json(es)
    scale = max(float(np.ptp(game.row)), float(np.ptp(game.col)), 1e-12)
    params = _params(args)
    if args.noise_sd is None:
        params = replace(params, noise_sd=0.05 * scale)
    match, result, sweep = _matching_part(game, es, params, None, args)
    report = {
        "source": {"matrix": args.matrix},
        "game": game.to_json(),
        "symmetric": game.is_symmetric(),
        "equilibria": eq_json,
        "hicks_optimal": hicks,
        "hicks_optimal_symmetric": _hicks_symmetric(es) if game.is_symmetric() else [],
        "degenerate": es.degenerate,
        "notes": list(es.notes),
        "dominant": dict(zip(("row", "col"), gm.dominant_strategies(game))),
        "matching": match,
    }
    return report, {"game": game, "es": es, "result": result, "comp": match, "sweep": sweep}


def _team_check(eg: emp.EmpiricalGame, es: gm.EquilibriumSet, hicks: list[int], T: float,
                rate: float, cw: float, solver: str) -> dict:
    """Table I: the team game's optimum, and whether Hicks-optimal EI play reaches it."""
    team = eg.team_game(T, rate, cw)
    best = gm.best_cells(team.row)
    t_es = gm.equilibria(team, solver)
    at_hicks = [float(es[i].row @ team.row @ es[i].col) for i in hicks]
    return {
        "total_time": T, "gain_rate": rate, "cost_weight": cw,
        "payoff": team.row.tolist(),
        "team_optimum": {"cells": [[eg.labels[i], eg.labels[j]] for i, j in best],
                         "value": float(team.row.max())},
        "equilibria": [e.to_json() for e in t_es],
        "team_payoff_at_hicks_optimal": at_hicks,
        "hicks_reaches_team_optimum": bool(at_hicks) and all(
            v >= float(team.row.max()) - 1e-9 * max(1.0, abs(float(team.row.max())))
            for v in at_hicks),
    }


def _aligned_check(eg: emp.EmpiricalGame, game: gm.MatrixGame, solver: str) -> dict:
    """Beyond the paper: the aligned game (both payoffs minus the pair's total EI) beside
    the EI game, and which symmetric pure profiles, and which of the team's best joint
    choices, are equilibria of each."""
    aligned = eg.aligned_game()
    a_es = gm.equilibria(aligned, solver)
    n = len(eg.labels)
    unit = np.eye(n)

    def eq_in(g: gm.MatrixGame, i: int, j: int) -> bool:
        return gm.is_equilibrium(g, unit[i], unit[j])

    best = gm.best_cells(aligned.row)
    return {
        "payoff": aligned.row.tolist(),
        "equilibria": [e.to_json() for e in a_es],
        "team_best": {"cells": [[eg.labels[i], eg.labels[j]] for i, j in best],
                      "total_ei": float(-aligned.row.max())},
        "team_best_is_equilibrium": {
            "ei_game": [eq_in(game, i, j) for i, j in best],
            "aligned_game": [eq_in(aligned, i, j) for i, j in best]},
        "symmetric_pure": [{"method": eg.labels[i], "total_ei": float(-aligned.row[i, i]),
                            "ei_game": eq_in(game, i, i), "aligned_game": eq_in(aligned, i, i)}
                           for i in range(n)],
    }


def _eq58_check(eg: emp.EmpiricalGame, es: gm.EquilibriumSet, T: float, rate: float,
                cw: float, solver: str) -> dict:
    """Eqs. (5)-(8) on this data: the eq. (5) payoff game against T*rate*(1 - EI), and
    whether its equilibria are those of the -EI game (they must be when cw == rate)."""
    pay = eg.payoff_game(T, rate, cw)
    ref = eg.one_minus_ei_game(T, rate)
    diff = float(np.max(np.abs(pay.row - ref.row)))
    p_es = gm.equilibria(pay, solver)

    def same(a: gm.EquilibriumSet, b: gm.EquilibriumSet) -> bool:
        return len(a) == len(b) and all(
            any(np.allclose(x.row, y.row, atol=1e-6) and np.allclose(x.col, y.col, atol=1e-6)
                for y in b) for x in a)

    rec = gm.MatrixGame.symmetric(-eg.recomputed_ei_matrix(), eg.labels)
    return {
        "max_abs_payoff_minus_T_rate_1_minus_ei": diff,
        "relative": diff / max(1e-12, float(np.max(np.abs(ref.row)))),
        "identity_exact": cw == rate,
        "payoff_game": pay.row.tolist(),
        "same_equilibria_as_ei_game": same(p_es, gm.equilibria(rec, solver)),
        "ei_field_vs_eq3_max_abs": eg.ei_record_discrepancy(),
    }


def _load_trials(args: argparse.Namespace) -> list[emp.TrialEvents]:
    sizes = args.group_size
    if sizes is not None and len(sizes) != len(args.events):
        raise _BadInput(f"--group-size needs one value per events file ({len(args.events)}), "
                        f"got {len(sizes)}")
    if not (math.isfinite(args.dt) and args.dt > 0):
        raise _BadInput(f"--dt must be a positive number of seconds, got {args.dt}")
    _check_total_size(args.events)
    return [emp.load_events(p, args.dt, None if sizes is None else sizes[k])
            for k, p in enumerate(args.events)]


def _check_total_size(paths: Sequence[str]) -> None:
    """The events files together within the one file's bound (each is checked again,
    regular and within the bound, as it is read): one command finishes in seconds."""
    total = 0
    for p in paths:
        try:
            total += os.stat(p).st_size
        except OSError:
            continue  # said, with its reason, when it is read
    if len(paths) > 1 and total > emp.MAX_EVENTS_BYTES:
        raise _BadInput(f"the {len(paths)} events files hold {total / 2**20:.1f} MiB together, "
                        f"more than the {emp.MAX_EVENTS_BYTES >> 20} MiB one command reads "
                        "(docs/game.md, \"Bounds on the input\"); analyse fewer at a time")


def analyse_events(args: argparse.Namespace) -> tuple[dict, dict]:
    """The empirical game of the events files, its equilibria, the eq. (5)-(8) and Table I
    checks, matching on it, and Assumption 1 drift.  Returns (report, plot data)."""
    trials = _load_trials(args)
    eg = emp.build_empirical(trials, args.pair_tol, args.min_count)
    game = eg.ei_game()
    es = gm.equilibria(game, args.solver)
    eq_json, hicks = _equilibria_json(es)
    T = args.total_time if args.total_time is not None else max(
        t.end_tick for t in trials) * args.dt
    if not (math.isfinite(T) and T > 0):
        raise _BadInput(f"total time must be > 0 seconds, got {T}")
    rate = args.gain_rate
    cw = rate if args.cost_weight is None else args.cost_weight
    if not (math.isfinite(cw) and cw >= 0):
        raise _BadInput(f"--cost-weight must be >= 0, got {cw}")
    gm.linear_gain(rate)  # validates the rate
    params = _params(args)
    if args.noise_sd is None:
        sd = eg.payoff_sd()
        noise = (sd, sd.T)
    else:
        noise = None
    match, result, sweep = _matching_part(game, es, params, noise, args)
    halves = {t.source: emp.halves_drift(t, args.split) for t in trials}
    by_size = emp.group_size_drift(trials) if len({t.group_size for t in trials}) > 1 else []
    report = {
        "source": {"events": list(args.events),
                   "group_sizes": [t.group_size for t in trials]},
        "pairing": eg.pairing.to_json(),
        "methods": list(eg.labels),
        "dropped_methods": [m.label for m in eg.dropped],
        # every method the robots used, in any valid event: one not in the game is said
        "methods_used": sorted({e.method.label for t in trials for e in t.events}),
        "cells": [c.to_json() for c in eg.cell_rows()],
        "game": game.to_json(),
        "symmetric": True,
        "equilibria": eq_json,
        "hicks_optimal": hicks,
        "hicks_optimal_symmetric": _hicks_symmetric(es),
        "degenerate": es.degenerate,
        "notes": list(es.notes),
        "eq5_8_check": _eq58_check(eg, es, T, rate, cw, args.solver),
        "team_game": _team_check(eg, es, hicks, T, rate, cw, args.solver),
        "aligned_game": _aligned_check(eg, game, args.solver),
        "matching": match,
        "assumption1": {
            "split": args.split,
            "halves": {src: [h.to_json() for h in rows] for src, rows in halves.items()},
            "group_size": [g.to_json() for g in by_size],
        },
    }
    data = {"game": game, "es": es, "result": result, "comp": match, "sweep": sweep,
            "halves": halves, "by_size": by_size}
    return report, data


# ---------------------------------------------------------------------- output


def _fmt(v) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "  -  "
    return f"{v:.4g}"


def _matrix_text(game: gm.MatrixGame) -> list[str]:
    w = max(8, *(len(x) for x in game.row_labels + game.col_labels))
    lines = [" " * (w + 2) + "".join(f"{c:>{2 * w + 6}}" for c in game.col_labels)]
    for i, r in enumerate(game.row_labels):
        cells = "".join(f"{'(' + _fmt(game.row[i, j]) + ', ' + _fmt(game.col[i, j]) + ')':>{2 * w + 6}}"
                        for j in range(game.shape[1]))
        lines.append(f"{r:>{w}}  {cells}")
    return lines


def _eq_text(report: dict, game: gm.MatrixGame) -> list[str]:
    lines = [f"Nash equilibria ({len(report['equilibria'])}, nashpy; * = Hicks-optimal, "
             "largest payoff sum):"]
    for k, e in enumerate(report["equilibria"]):
        row = ", ".join(f"{lab}={p:.3f}" for lab, p in zip(game.row_labels, e["row"]))
        col = ", ".join(f"{lab}={p:.3f}" for lab, p in zip(game.col_labels, e["col"]))
        mark = "*" if e["hicks_optimal"] else " "
        kind = ("pure " if e["pure"] else "mixed") + (" sym" if e["symmetric"] and
                                                       report["symmetric"] else "")
        lines.append(f" {mark}[{k}] {kind} row ({row})  col ({col})  payoffs "
                     f"({_fmt(e['payoffs'][0])}, {_fmt(e['payoffs'][1])})")
    if report["symmetric"] and report.get("hicks_optimal_symmetric"):
        lines.append("  Hicks-optimal among symmetric equilibria (those one population can "
                     f"reach): {report['hicks_optimal_symmetric']}")
    lines += [f"  note: {n}" for n in report["notes"]]
    return lines


def _aligned_text(a: dict, labels: Sequence[str]) -> list[str]:
    """The aligned game beside the EI game (beyond the paper, docs/aei.md)."""
    lines = ["Aligned game (beyond the paper, docs/aei.md): both payoffs -(EI row + EI column)",
             "  " + " ".join(f"{lab:>10}" for lab in ("", *labels))]
    for lab, row in zip(labels, a["payoff"]):
        lines.append("  " + f"{lab:>10} " + " ".join(f"{_fmt(v):>10}" for v in row))
    best = ", ".join(f"({x}, {y})" for x, y in a["team_best"]["cells"])
    yes = lambda v: "yes" if all(v) else "no"  # noqa: E731
    lines.append(f"  team's best joint choice {best}: total EI {_fmt(a['team_best']['total_ei'])}; "
                 f"an equilibrium of the EI game: {yes(a['team_best_is_equilibrium']['ei_game'])}, "
                 f"of the aligned game: {yes(a['team_best_is_equilibrium']['aligned_game'])}")
    lines.append("  all robots on one method: total EI, equilibrium of the EI game / of the "
                 "aligned game")
    for r in a["symmetric_pure"]:
        lines.append(f"    {r['method']:>10}  {_fmt(r['total_ei']):>7}  "
                     f"{yes([r['ei_game']]):>3} / {yes([r['aligned_game']])}")
    lines.append(f"  aligned game's equilibria: {len(a['equilibria'])}")
    return lines


def _matching_text(report: dict, game: gm.MatrixGame) -> list[str]:
    m = report["matching"]
    p = m["params"]
    c = m["comparison"]
    lines = [f"Anonymous random matching ({m['mode']}, M={p['population']}, rounds={p['rounds']}, "
             f"rho={p['rho']}, gamma={p['gamma']}, beta={p['beta']}, seed={m['seed']}):"]
    avg = ", ".join(f"{lab}={v:.3f}" for lab, v in zip(game.row_labels, c["row_average"]))
    lines.append(f"  time-averaged shares over the last {p['average_fraction']:.0%}: {avg}")
    if m["mode"] == "two-population":
        avg = ", ".join(f"{lab}={v:.3f}" for lab, v in zip(game.col_labels, c["col_average"]))
        lines.append(f"  column population: {avg}")
    if c["equilibrium"] is None:
        lines.append("  no comparable equilibrium (no symmetric one found)")
    else:
        lines.append(f"  nearest comparable equilibrium [{c['equilibrium_index']}]: distance "
                     f"{c['distance']:.3f} (max-norm); shares fluctuate with sd up to "
                     f"{c['fluctuation']:.3f}; exploration alone forces >= "
                     f"{c['exploration_floor']:.3f}")
    if m["exploration_sweep"]:
        lines.append(f"  exploration sweep (seeds {m['sweep_seeds']}): beta -> mean/worst "
                     "distance (floor)")
        for r in m["exploration_sweep"]:
            lines.append(f"    beta={r['beta']:<5g} {r['mean_distance']:.3f} / "
                         f"{r['max_distance']:.3f}  ({r['exploration_floor']:.3f})")
    return lines


def render_text(report: dict, game: gm.MatrixGame) -> str:
    """The human-readable report."""
    out: list[str] = []
    if "pairing" in report:
        pr = report["pairing"]
        out += [f"warning: {w}" for w in sample_size_warnings(report)]
        out.append(f"Events: {pr['n_files']} file(s), {pr['n_lines']} events, {pr['n_invalid']} "
                   f"invalid, {pr['n_pairs']} paired conflicts (tolerance {pr['tol_ticks']} "
                   f"ticks), {pr['n_unpaired']} unpaired events")
        if report["dropped_methods"]:
            out.append(f"  methods dropped for unobserved cells: "
                       f"{', '.join(report['dropped_methods'])}")
        out.append("")
        out.append("Per cell (a robot using OWN against OTHER): n events, mean [95% CI]")
        out.append(f"  {'own':>10} {'other':>10} {'n':>5}  " +
                   "  ".join(f"{q:>24}" for q in emp.QUANTITIES))
        for c in report["cells"]:
            vals = "  ".join(f"{_fmt(c[q]['mean']):>7} [{_fmt(c[q]['ci'][0])}, "
                             f"{_fmt(c[q]['ci'][1])}]".rjust(24) for q in emp.QUANTITIES)
            out.append(f"  {c['own']:>10} {c['other']:>10} {c['n_events']:>5}  {vals}")
        out.append("")
        out.append("EI game (Table III): cell = (row payoff -EI, column payoff -EI)")
    else:
        out.append(f"Game from {report['source']['matrix']}"
                   f"{' (symmetric)' if report['symmetric'] else ''}: cell = (row, column)")
    out += _matrix_text(game)
    out.append("")
    out += _eq_text(report, game)
    if "eq5_8_check" in report:
        e = report["eq5_8_check"]
        t = report["team_game"]
        out.append("")
        out.append(f"Eqs. (5)-(8), T={_fmt(t['total_time'])} s, gain {t['gain_rate']}*t, cost "
                   f"weight {t['cost_weight']}: max |eq.(5) payoff - T*rate*(1-EI)| = "
                   f"{_fmt(e['max_abs_payoff_minus_T_rate_1_minus_ei'])} "
                   f"({'exact identity' if e['identity_exact'] else 'cost weight != gain rate'}); "
                   f"same equilibria as the -EI game: {e['same_equilibria_as_ei_game']}; "
                   f"|ei field - eq.(3)| <= {_fmt(e['ei_field_vs_eq3_max_abs'])}")
        opt = ", ".join(f"({a}, {b})" for a, b in t["team_optimum"]["cells"])
        out.append(f"Team game (Table I, K*U): optimum {opt} = {t['team_optimum']['value']:.6g}; "
                   f"team payoff at the Hicks-optimal EI equilibrium "
                   f"{', '.join(f'{v:.6g}' for v in t['team_payoff_at_hicks_optimal'])} "
                   f"(reaches the optimum: {t['hicks_reaches_team_optimum']})")
    if "aligned_game" in report:
        out.append("")
        out += _aligned_text(report["aligned_game"], game.row_labels)
    out.append("")
    out += _matching_text(report, game)
    if "assumption1" in report:
        a1 = report["assumption1"]
        out.append("")
        out.append(f"Assumption 1, early vs late (split at {a1['split']:.0%} of the trial): "
                   "method quantity early -> late, relative change, Welch p")
        for src, rows in a1["halves"].items():
            out.append(f"  {src}")
            for r in rows:
                out.append(f"    {r['method']:>10} {r['quantity']:>9} {_fmt(r['early']['mean']):>8}"
                           f" -> {_fmt(r['late']['mean']):>8}  {_fmt(r['relative']):>8}  "
                           f"p={_fmt(r['p_value'])}")
        if a1["group_size"]:
            out.append("Assumption 1 across group sizes: method quantity [size: mean], "
                       "relative range")
            for r in a1["group_size"]:
                vals = "  ".join(f"{n}: {_fmt(e['mean'])}"
                                 for n, e in zip(r["group_sizes"], r["estimates"]))
                out.append(f"    {r['method']:>10} {r['quantity']:>9}  {vals}   "
                           f"{_fmt(r['relative_range'])}")
    if report.get("plots"):
        out.append("")
        out.append("Plots: " + ", ".join(report["plots"]))
    return "\n".join(out)


def _jsonable(x):
    """Plain JSON: numpy scalars to Python, non-finite floats to null."""
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(float(x)) else None
    return x


def _plot(final: Path, draw) -> str:
    """``draw(path)`` into a temporary file renamed onto ``final`` once it is complete."""
    from ei_sim.output import atomic_path

    with atomic_path(final, "plot") as tmp:
        draw(tmp)
    return str(final)


def write_plots(out_dir: Path, data: dict) -> list[str]:
    """Population shares, exploration sweep, and Assumption 1 plots into ``out_dir``; each
    file appears whole or not at all (:class:`ei_sim.output.OutputError`)."""
    from ei_sim.experiments.game import plots as gp

    out_dir.mkdir(parents=True, exist_ok=True)
    game: gm.MatrixGame = data["game"]
    result: mt.MatchingResult = data["result"]
    idx = data["comp"]["comparison"]["equilibrium_index"]
    eq = data["es"][idx] if idx >= 0 else None
    paths = [_plot(out_dir / "population_shares.png", lambda p: gp.plot_population(
        result, eq, game.row_labels, game.col_labels, p))]
    if data["sweep"]:
        paths.append(_plot(out_dir / "exploration_sweep.png",
                           lambda p: gp.plot_sweep(data["sweep"], p)))
    for k, (src, rows) in enumerate(data.get("halves", {}).items()):
        name = "assumption1_halves.png" if k == 0 else f"assumption1_halves_{k}.png"
        paths.append(_plot(out_dir / name, lambda p, rows=rows, src=src: gp.plot_halves(
            rows, p, f"Assumption 1, early vs late: {Path(src).name}")))
    if data.get("by_size"):
        paths.append(_plot(out_dir / "assumption1_group_size.png",
                           lambda p: gp.plot_group_size(data["by_size"], p)))
    return paths


def run(args: argparse.Namespace) -> int:
    """Run the analysis the flags ask for; 0 on success, 2 on bad input, 1 when a plot
    cannot be written."""
    from ei_sim.output import OutputError

    try:
        if args.matrix and args.events:
            raise _BadInput("give either events files or --matrix FILE, not both")
        if not args.matrix and not args.events:
            raise _BadInput("nothing to analyse: give events files or --matrix FILE")
        if args.matrix:
            game = gm.load_game(args.matrix)
            report, data = analyse_matrix(game, args)
        else:
            report, data = analyse_events(args)
            game = data["game"]
        if args.out:
            report["plots"] = write_plots(Path(args.out), data)
    except (gm.GameError, emp.EmpiricalError, _BadInput) as exc:
        print(f"ei-forage game: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OutputError as exc:
        print(f"ei-forage game: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"ei-forage game: error: {exc.strerror or exc}: {exc.filename or ''}".rstrip(": "),
              file=sys.stderr)
        return EXIT_BAD_INPUT
    for w in sample_size_warnings(report):
        print(f"ei-forage game: warning: {w}", file=sys.stderr)
    if args.json:
        print(json.dumps(_jsonable(report), allow_nan=False))
    else:
        print(render_text(report, game))
    return 0


#: a cell's estimate, and an equilibrium resting on it, wants at least this many conflicts
MIN_CELL_CONFLICTS = 10


def sample_size_warnings(report: dict) -> list[str]:
    """What the equilibria rest on, when it is thin: few paired conflicts among the
    events, cells of the game estimated from fewer than ``MIN_CELL_CONFLICTS``."""
    pr, cells = report.get("pairing"), report.get("cells")
    if not pr or cells is None:
        return []  # a game given as a matrix: no samples
    out = []
    thin = [c for c in cells if c["n_conflicts"] < MIN_CELL_CONFLICTS]
    pairs, events = pr["n_pairs"], pr["n_lines"]
    if thin or pairs < 5 * MIN_CELL_CONFLICTS:
        worst = min(cells, key=lambda c: c["n_conflicts"], default=None)
        out.append(f"the game's equilibria rest on {pairs} paired conflicts of {events} events"
                   + (f"; {len(thin)} cell(s) have fewer than {MIN_CELL_CONFLICTS} conflicts "
                      f"(fewest: ({worst['own']}, {worst['other']}) with {worst['n_conflicts']})"
                      if thin else "")
                   + "; read the payoffs and equilibria as indicative (more or longer runs: "
                     "docs/game.md)")
    kept = report.get("methods") or []
    dropped = list(report.get("dropped_methods") or [])
    dropped += [m for m in report.get("methods_used") or [] if m not in kept and m not in dropped]
    if dropped:  # a method the robots used is not in the game: say so where it is seen
        out.append(f"the game is {len(kept)}x{len(kept)}: {', '.join(dropped)} left out "
                   "(the robots used it, but no paired conflict observed every cell it needs)")
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m ei_sim.cli.game ...``: the same as ``ei-forage game ...``."""
    parser = argparse.ArgumentParser(prog="ei-forage game", description=__doc__.split("\n")[0])
    add_arguments(parser)
    try:
        return run(parser.parse_args(argv))
    except BrokenPipeError:  # `... | head`: as ei-forage's own main
        return 0


if __name__ == "__main__":
    sys.exit(main())

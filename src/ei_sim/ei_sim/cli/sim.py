"""``ei-forage sim``: one headless trial in one process."""

from __future__ import annotations

import argparse
import json
import sys
from contextlib import ExitStack

from ei_coordination.config import ConfigError

from ei_sim.cli.common import add_trial_arguments, config_from_args, progress_bar
from ei_sim.output import OutputError, open_output
from ei_sim.world.summary import format_summary, to_json


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_trial_arguments(p)
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--events", metavar="FILE", default=None,
                   help="write every closed conflict event as one JSON line to FILE")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="progress bar on stderr (default: when stderr is a terminal)")


def run(args: argparse.Namespace) -> int:
    from ei_coordination.selectors import load_needs

    from ei_sim.cli.usage import fail
    from ei_sim.world.runner import run_trial

    try:
        cfg = config_from_args(args)
        thresholds = load_needs(cfg)  # what the selector reads first (ACIM's thresholds)
    except ConfigError as e:
        return fail(str(e))
    try:  # opened (under a temporary name) before the trial: a bad path costs no trial
        with ExitStack() as stack:
            try:
                events_out = (stack.enter_context(open_output(args.events, "events file"))
                              if args.events else None)
            except OutputError as e:
                return fail(str(e))  # bad input: exit 2
            with progress_bar(cfg.ticks, f"sim {cfg.robots} robots", args.progress) as bar:
                result = run_trial(cfg, args.seed, thresholds=thresholds, progress=bar.update)
            if events_out is not None:
                for ev in sorted(result.events, key=lambda e: (e.start_tick, e.robot)):
                    events_out.write(json.dumps(ev.to_json(), sort_keys=True) + "\n")
    except OutputError as e:  # a full disk, found while writing: exit 1
        print(f"ei-forage: error: {e}", file=sys.stderr)
        return 1
    if args.json:
        print(to_json(result.summary))
    else:
        print(format_summary(result.summary))
    return 0

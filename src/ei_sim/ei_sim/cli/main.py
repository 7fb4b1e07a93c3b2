"""``ei-forage``: the project's one command line.

Each subcommand lives in its own module exposing ``add_arguments(parser)`` and
``run(args) -> int``; this file only registers them (imported lazily, by name, so
``ei-forage sim`` never loads rclpy).  Bad input of any kind ends with one line on stderr
and exit status 2, never a traceback: the code below the command line raises, and the
subcommand's ``run`` prints the line with :func:`ei_sim.cli.usage.fail` (a subcommand never
imports this module back).
"""

from __future__ import annotations

import importlib
import sys

from ei_sim.cli.usage import Parser, UsageError, fail

# name -> (module, one-line help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "sim": ("ei_sim.cli.sim", "run one headless trial in one process"),
    "launch": ("ei_sim.cli.launch", "run one trial as a ROS 2 node graph (simulator, recorder, N robot nodes)"),
    "robots": ("ei_sim.cli.robots", "run some of a trial's robots on this host, for a simulator on another"),
    "keygen": ("ei_sim.cli.keygen", "write a fresh shared key for the hosts of a multi-host run"),
    "demo": ("ei_sim.cli.demo", "the quick-start demo: a short ROS 2 trial with a recorded bag"),
    "replay": ("ei_sim.cli.replay", "republish a recorded bag on its topics, with /clock"),
    "view": ("ei_sim.cli.view", "serve the built-in live view of a run's Foxglove WebSocket"),
    "report": ("ei_sim.cli.report", "summary, plots and animation of a recorded bag"),
    "sweep": ("ei_sim.cli.sweep", "run a declarative batch of trials in parallel"),
    "analyze": ("ei_sim.cli.analyze", "statistics, Figure-2 plots and report of a sweep"),
    "acim-train": ("ei_sim.cli.acim_train", "learn ACIM's CCC thresholds offline"),
    "game": ("ei_sim.cli.game", "EI matrix games, equilibria and population convergence"),
}


#: the subcommands that run kernels in their own process: a compile there is announced
COMPILING = frozenset({"sim", "launch", "demo", "robots", "acim-train", "game"})


def build_parser(argv: list[str]) -> Parser:
    parser = Parser(prog="ei-forage", description="Adaptive multi-robot coordination by the "
                    "Effectiveness Index: foraging trials, ROS 2 graph, experiments, analysis.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    sub.required = True
    wanted = next((a for a in argv if not a.startswith("-")), None)
    for name, (module, help_) in SUBCOMMANDS.items():
        p = sub.add_parser(name, help=help_, description=help_)
        if name == wanted:  # only the chosen subcommand's module is imported
            mod = _load(module)
            if mod is not None:
                mod.add_arguments(p)
                p.set_defaults(_run=mod.run)
    return parser


def _load(module: str):
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as e:
        if e.name == module:
            return None
        raise


def _load_plugins() -> str | None:
    """Import the plugins the user named (EI_FORAGING_PLUGINS) before any table is read;
    the error's one line when one cannot be loaded."""
    from ei_coordination import plugins

    if not plugins.entries():
        return None
    from ei_coordination.methods import registry

    try:
        registry.load()
    except plugins.PluginError as e:
        return str(e)
    return None


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    problem = _load_plugins()
    if problem is not None:
        return fail(problem)
    try:
        args = build_parser(argv).parse_args(argv)
    except UsageError as e:
        print(str(e), file=sys.stderr)
        return 2
    run = getattr(args, "_run", None)
    if run is None:
        return fail(f"the {args.command!r} command is not available in this build")
    try:
        if args.command not in COMPILING:
            return int(run(args) or 0)
        from ei_sim.cli.notices import CompileNotice

        with CompileNotice():
            return int(run(args) or 0)
    except KeyboardInterrupt:
        print("ei-forage: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0


if __name__ == "__main__":
    sys.exit(main())

"""``ei-forage``, the one command line: :mod:`.main` registers the subcommands, each a
module with ``add_arguments(parser)`` and ``run(args) -> int``; :mod:`.common` holds the
flags several of them share (config, seed, world)."""

"""``ei-forage keygen PATH``: a fresh random key for the hosts of a multi-host run
(:func:`ei_sim.auth.write_key_file`; docs/hosts.md, "The shared key")."""

from __future__ import annotations

import argparse
import sys

from ei_coordination.config import ConfigError


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = ("Write a fresh random key (256 bits, 64 hex digits) to PATH, readable by "
                     "its owner only. Copy it to every host of a multi-host run and give it "
                     "to `launch --remote-robots ... --key-file PATH` and `robots --key-file "
                     "PATH`. An existing file is never overwritten.")
    p.add_argument("path", metavar="PATH", help="the key file to create (it must not exist)")


def run(args: argparse.Namespace) -> int:
    from ei_sim.auth import write_key_file
    from ei_sim.cli.usage import fail

    try:
        path = write_key_file(args.path)
    except ConfigError as e:
        return fail(str(e))
    print(f"ei-forage: wrote a new key to {path} (mode 0600); copy it to every host of the run",
          file=sys.stderr)
    return 0

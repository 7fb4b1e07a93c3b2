"""Run the documented commands: every command block of README.md and docs/*.md marked
runnable, and the examples of README's command table, in a scratch folder, on a short
duration; fail on any non-zero exit (issue 32).

A fenced block is a *command block* when its language is ``sh``/``console``/``python`` or
a line of it starts with ``$ `` or ``ei-forage ``.  Each command block carries a marker on
the line before its fence:

* ``<!-- check-docs: run -->``: its commands are run.  In a transcript (lines starting
  with ``$ ``) only those lines are commands; a line ending in ``\\`` continues on the
  next.  ``ei-forage sim``, ``launch`` and ``demo`` get ``--duration`` of at most
  ``--short`` seconds (default 10), so the check stays quick.
* ``<!-- check-docs: run as written -->``: run, durations unchanged (a game needs its
  conflicts).
* ``<!-- check-docs: skip REASON -->``: not run, for the reason given (hours of trials,
  other hosts, fixed ports, writes into the repository).

An unmarked command block is an error, so a new one is either run or says why not.
``ei-forage`` is the virtual environment's (``.venv/bin`` first on PATH).  Each page's
blocks run in order in a scratch folder of the page's own (so a page's commands must make
the files they read), with ``.venv`` and ``scripts`` linked into it.

    .venv/bin/python scripts/check_docs.py            # run them all
    .venv/bin/python scripts/check_docs.py --list     # what would run, what is skipped
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MARK = re.compile(r"<!--\s*check-docs:\s*(run as written|run|skip)\s*(.*?)\s*-->")
SHORTENED = ("sim", "launch", "demo")
#: README's command table: examples not run, and why (each is covered elsewhere)
TABLE_SKIPS = {
    "--remote-robots": "robots on other hosts (tests/test_hosts_netns.py runs them in namespaces)",
    "ei-forage robots": "runs beside a launcher on another host (tests/test_hosts_netns.py)",
    "sweep fig2a": "Figure 2(a) is 1.7-2.8 h on 2 cores; docs/experiments.md's `sweep quick` runs instead",
    "analyze results/fig2a": "needs the fig2a sweep; `analyze` runs on `sweep quick` (docs/experiments.md)",
    "--foxglove": "serves the live view on fixed ports (tests/test_live.py uses free ones)",
    "view --connect": "needs a live server to connect to (tests/test_view_browser.py)",
    "acim-train": "trains for about 8 min on 2 cores (tests/test_acim.py trains a small grid)",
}


@dataclass
class Block:
    source: str  # file:line
    lang: str
    lines: list[str]
    mode: str = ""  # run, run as written, skip, or "" (unmarked)
    reason: str = ""
    commands: list[str] = field(default_factory=list)


def _is_command_block(lang: str, lines: list[str]) -> bool:
    if lang in ("sh", "console", "bash", "python"):
        return True
    return any(l.startswith("$ ") or l.startswith("ei-forage ") for l in lines)


def _commands(lang: str, lines: list[str]) -> list[str]:
    if lang == "python":
        return ["\n".join(lines)]
    transcript = any(l.startswith("$ ") for l in lines)
    out: list[str] = []
    pending = ""
    for line in lines:
        if transcript and not pending:
            if not line.startswith("$ "):
                continue
            line = line[2:]
        if not pending and (not line.strip() or line.lstrip().startswith("#")):
            continue
        if line.rstrip().endswith("\\"):
            pending += line.strip()[:-1].rstrip() + " "
            continue
        out.append((pending + line.strip()).strip())
        pending = ""
    return out


def blocks_of(path: Path) -> list[Block]:
    """The command blocks of one markdown file, with their markers."""
    text = path.read_text().split("\n")
    out: list[Block] = []
    i = 0
    while i < len(text):
        line = text[i]
        if line.startswith("```"):
            lang, start = line[3:].strip(), i
            body = []
            i += 1
            while i < len(text) and not text[i].startswith("```"):
                body.append(text[i])
                i += 1
            if _is_command_block(lang, body):
                prev = next((text[k] for k in range(start - 1, -1, -1) if text[k].strip()), "")
                m = MARK.search(prev)
                b = Block(f"{path.relative_to(ROOT)}:{start + 1}", lang, body)
                if m:
                    b.mode, b.reason = m.group(1), m.group(2)
                    b.commands = _commands(lang, body) if b.mode != "skip" else []
                out.append(b)
        i += 1
    return out


def table_examples(readme: Path) -> list[Block]:
    """README's command table: each row's example commands, `ei-forage sim` first."""
    out = []
    for n, line in enumerate(readme.read_text().split("\n"), 1):
        if not line.startswith("| `ei-forage") and not line.startswith("| `--") \
                and not line.startswith("| `launch"):
            continue
        example = line.rstrip(" |").rsplit(" | ", 1)[-1]
        cmds = [c for c in re.findall(r"`([^`]+)`", example) if c.startswith("ei-forage ")]
        cmds.sort(key=lambda c: not c.startswith("ei-forage sim "))  # a file's maker first
        for c in cmds:
            skip = next((why for key, why in TABLE_SKIPS.items() if key in c), "")
            out.append(Block(f"README.md:{n} (command table)", "sh", [c],
                             "skip" if skip else "run", skip, [] if skip else [c]))
    return out


def all_blocks() -> list[Block]:
    files = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
    blocks = table_examples(ROOT / "README.md")
    for f in files:
        blocks += blocks_of(f)
    return blocks


#: the subcommands that start ROS 2 participants: a page with one of them runs in the
#: test suite's serial ROS tier, the other pages in its parallel tier
ROS_SUBCOMMANDS = ("launch", "robots", "replay", "demo")


def _starts_ros(command: str) -> bool:
    try:
        words = shlex.split(command, comments=True)
    except ValueError:
        words = command.split()
    return (len(words) > 1 and words[0] == "ei-forage" and words[1] in ROS_SUBCOMMANDS) or \
        "--foxglove" in words


def page_of(b: Block) -> str:
    return b.source.partition(":")[0]


def runnable_pages() -> dict[str, bool]:
    """The pages with runnable blocks, in order, each with whether one of its commands
    starts ROS 2 (``--only PAGE:`` runs one page's blocks)."""
    pages: dict[str, bool] = {}
    for b in all_blocks():
        if b.mode.startswith("run"):
            page = page_of(b)
            pages[page] = pages.get(page, False) or any(_starts_ros(c) for c in b.commands)
    return pages


def shorten(command: str, short: float) -> str:
    """``ei-forage sim|launch|demo`` with ``--duration`` at most ``short`` seconds."""
    try:
        words = shlex.split(command, comments=True)
    except ValueError:
        return command
    if len(words) < 2 or words[0] != "ei-forage" or words[1] not in SHORTENED:
        return command
    m = re.search(r"--duration[ =](\d+(?:\.\d+)?)", command)
    if m:
        if float(m.group(1)) <= short:
            return command
        return command[:m.start(1)] + f"{short:g}" + command[m.end(1):]
    head, sep, comment = command.partition(" #")
    return f"{head.rstrip()} --duration {short:g}" + (f"  #{comment}" if sep else "")


def run_block(b: Block, work: Path, short: float, timeout: float) -> list[str]:
    """Run a block's commands in ``work``; the failures, one line each."""
    env = dict(os.environ, PATH=f"{ROOT / '.venv' / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}")
    env.pop("PYTHONPATH", None)
    failures = []
    for c in b.commands:
        if b.lang == "python":
            argv = [str(ROOT / ".venv" / "bin" / "python"), "-c", c]
            shown = "python block"
        else:
            c = c if b.mode == "run as written" else shorten(c, short)
            argv, shown = ["bash", "-c", c], c
        t = time.monotonic()
        try:
            r = subprocess.run(argv, cwd=work, env=env, capture_output=True, text=True,
                               timeout=timeout, stdin=subprocess.DEVNULL)
        except subprocess.TimeoutExpired:
            failures.append(f"{b.source}: `{shown}` did not end in {timeout:g} s")
            continue
        secs = time.monotonic() - t
        tail = (r.stderr.strip().splitlines() or [""])[-1][:200]
        status = "ok" if r.returncode == 0 else f"exit {r.returncode}"
        print(f"  {status:>7} {secs:6.1f} s  {shown[:110]}", flush=True)
        if r.returncode != 0 or "Traceback" in r.stderr:
            failures.append(f"{b.source}: `{shown}` exit {r.returncode}: {tail}")
    return failures


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--list", action="store_true", help="list the blocks; run nothing")
    ap.add_argument("--short", type=float, default=10.0, metavar="SECONDS",
                    help="the longest --duration of a shortened command (default 10)")
    ap.add_argument("--timeout", type=float, default=300.0, metavar="SECONDS",
                    help="per command (default 300)")
    ap.add_argument("--only", default="", metavar="TEXT",
                    help="run only the blocks whose file:line contains TEXT")
    args = ap.parse_args(argv)
    blocks = all_blocks()
    unmarked = [b for b in blocks if not b.mode]
    skipped = [b for b in blocks if b.mode == "skip"]
    no_reason = [b for b in skipped if not b.reason]
    runnable = [b for b in blocks if b.mode.startswith("run") and args.only in b.source]
    print(f"check_docs: {len(runnable)} blocks to run, {len(skipped)} skipped (with their "
          f"reasons), {len(unmarked)} unmarked")
    problems = [f"{b.source}: a command block with no check-docs marker" for b in unmarked]
    problems += [f"{b.source}: skipped with no reason" for b in no_reason]
    if args.list:
        for b in blocks:
            print(f"  {b.mode or 'UNMARKED':>14}  {b.source}  {b.reason}")
    else:
        with tempfile.TemporaryDirectory(prefix="ei_check_docs_") as tmp:
            for b in runnable:  # one scratch folder a page: its blocks run in order there
                work = Path(tmp) / page_of(b).replace("/", "_")
                if not work.exists():
                    work.mkdir()
                    for name in (".venv", "scripts"):
                        (work / name).symlink_to(ROOT / name)
                print(f"{b.source} ({b.mode})", flush=True)
                problems += run_block(b, work, args.short, args.timeout)
    for p in problems:
        print(f"check_docs: FAILED {p}", file=sys.stderr)
    print(f"check_docs: {'ok' if not problems else f'{len(problems)} problem(s)'}")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())

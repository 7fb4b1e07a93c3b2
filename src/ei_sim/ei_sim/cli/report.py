"""``ei-forage report FILE.mcap``: summary, pictures and animation of a recorded run.

Needs no ROS runtime: the bag is read with :mod:`ei_msgs_py.bag` and decoded with the
project's codecs (:mod:`ei_sim.bags.summary`).  The summary has the fields of the run's
``--json`` and is *recomputed* from the per-tick messages, then compared with the
``/trial/summary`` message the simulator published (one line on stderr says whether they
agree).  Pictures (:mod:`ei_sim.bags.plots`, matplotlib imported only here) go to
``--out``.

Damaged input: a bag cut short (a recorder killed mid-run) is reported as truncated on
one warning line, and everything before the cut is summarized and drawn (exit 0;
``--strict`` makes it exit 2).  A file that is not MCAP, is empty, or is not the
recording of a foraging run gets one error line and exit 2.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from ei_sim.cli.common import positive_int
from ei_sim.output import OutputError, write_text

__all__ = ["add_arguments", "run", "default_out_dir", "cut_short"]


def _times(text: str) -> list[float]:
    try:
        values = [float(t) for t in text.split(",") if t.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated seconds, e.g. 0,600,1200; got {text!r}") from None
    if any(v < 0 for v in values):
        raise argparse.ArgumentTypeError("snapshot times must be >= 0 s")
    return values


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("bag", metavar="FILE.mcap", help="a bag recorded by ei-forage launch --record")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="directory for summary.json and the pictures "
                        "(default: FILE_report beside the bag)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--snapshots", type=_times, default=None, metavar="T1,T2,...",
                   help="sim times (s) of the arena snapshots (default: start, middle, end)")
    p.add_argument("--no-plots", dest="plots", action="store_false",
                   help="write summary.json only")
    p.add_argument("--animate", metavar="OUT.gif", default=None,
                   help="also render the arena as an animation (.gif; .mp4 needs ffmpeg)")
    p.add_argument("--fps", type=positive_int, default=10,
                   help="animation frames per second (default 10)")
    p.add_argument("--every", type=positive_int, default=None, metavar="N",
                   help="one animation frame every N ticks (default: at most --max-frames)")
    p.add_argument("--max-frames", type=positive_int, default=200, metavar="N",
                   help="frame budget when --every is not given (default 200)")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                   help="--animate's progress bar on stderr (default: when stderr is a terminal)")
    p.add_argument("--strict", action="store_true",
                   help="a truncated bag is an error (exit 2) instead of a warning")
    p.add_argument("--check", action="store_true",
                   help="exit 1 when the recomputed summary differs from the recorded one")


def default_out_dir(bag: Path) -> Path:
    return bag.with_name(bag.stem + "_report")


def _warn(kind: str, message: str) -> None:
    print(f"ei-forage: {kind}: {message}", file=sys.stderr)


def cut_short(rec) -> str | None:
    """One line when the bag holds less than the whole trial (a run stopped by Ctrl-C,
    a crash, a killed recorder): where it stops, of how long a trial; None otherwise."""
    if rec.complete or not rec.config_known:
        return None
    end = max(rec.last_tick, 0) * rec.dt
    return (f"the run was cut short: the bag ends at sim time {end:.1f} s of the trial's "
            f"{rec.config.duration_s:g} s (tick {max(rec.last_tick, 0)} of {rec.config.ticks}); "
            "checkpoints after that are unknown (?)")


def _summary_text(summary, rec) -> str:
    """The summary's JSON (``sim --json``'s, for a whole bag); for a bag that holds less
    than the trial (cut, damaged, or ending before the trial did) also ``truncated: true``
    and ``recorded_s`` (the sim time it covers), with ``duration_s`` that time and
    ``planned_duration_s`` the trial's length."""
    import json

    from ei_sim.world.summary import to_json

    text = to_json(summary)
    if rec.truncation is None and rec.complete:
        return text
    data = json.loads(text)
    recorded = round(max(rec.last_tick, 0) * rec.dt, 6)
    data["truncated"] = True
    data["recorded_s"] = recorded
    if data.get("duration_s") is not None and recorded < data["duration_s"]:
        data["planned_duration_s"] = data["duration_s"]
        data["duration_s"] = recorded
    return json.dumps(data, sort_keys=True)


def _staged(out: Path, write) -> list[Path]:
    """``write(folder)`` into a temporary folder inside ``out``, whose files are then
    renamed into ``out``: a picture appears whole or not at all (OutputError)."""
    import shutil
    import tempfile

    try:
        stage = Path(tempfile.mkdtemp(prefix=".report-", dir=out))
    except OSError as e:
        raise OutputError(f"cannot write the report's pictures in {str(out)!r}: "
                          f"{e.strerror or e}") from None
    try:
        written = write(stage)
        final = []
        for p in written:
            os.replace(p, out / Path(p).name)
            final.append(out / Path(p).name)
        return final
    except OSError as e:
        raise OutputError(f"cannot write the report's pictures in {str(out)!r}: "
                          f"{e.strerror or e}") from None
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def run(args: argparse.Namespace) -> int:
    from ei_msgs_py.bag.errors import BagError, DamagedBagError, TruncatedBagError

    from ei_sim.bags.summary import compare_summaries, describe_diagnostics, read_run, recompute_summary
    from ei_sim.cli.usage import fail
    from ei_sim.world.summary import format_summary, to_json

    bag = Path(args.bag)
    if args.animate is not None and Path(args.animate).suffix.lower() not in (".gif", ".mp4",
                                                                              ".m4v", ".mov"):
        return fail(f"--animate {args.animate!r}: give a .gif (or .mp4) file name")
    try:
        rec = read_run(bag, strict=args.strict)
    except TruncatedBagError as e:
        return fail(f"{e} (--strict)" if args.strict else str(e))
    except BagError as e:
        return fail(str(e))
    except IsADirectoryError:
        return fail(f"{bag} is a directory without a single .mcap file")
    except OSError as e:
        return fail(f"cannot read {bag}: {e.strerror or e}")
    if isinstance(rec.truncation, DamagedBagError):
        t = rec.truncation
        _warn("warning", f"{t} (sim time {max(rec.last_tick, 0) * rec.dt:.1f} s); reporting "
                         "what precedes the damage")
    elif rec.truncation is not None:
        t = rec.truncation
        _warn("warning", f"bag truncated at byte {t.bytes_read} of {t.file_size} "
                         f"(sim time {max(rec.last_tick, 0) * rec.dt:.1f} s): "
                         f"{t.messages_read} messages read; reporting what precedes the cut")
    cut = cut_short(rec) if rec.truncation is None else None  # a truncated one said where
    if cut is not None:
        _warn("warning", cut)
    for note in rec.notes:
        _warn("note", note)

    summary = recompute_summary(rec)
    out = Path(args.out) if args.out else default_out_dir(bag)
    try:
        out.mkdir(parents=True, exist_ok=True)
        text = _summary_text(summary, rec)
        write_text(out / "summary.json", text + "\n", "the report's summary")
    except OSError as e:
        return fail(f"cannot write to {out}: {e.strerror or e}")
    except OutputError as e:
        print(f"ei-forage: error: {e}", file=sys.stderr)
        return 1
    print(text if args.json else format_summary(summary, unknown="?"))

    said = describe_diagnostics(rec.diagnostics)
    if said:
        _warn("note", f"the run's graph: {said}")
    status = 0
    if rec.recorded_summary is None:
        _warn("note", "the bag has no /trial/summary message; nothing to compare with")
    else:
        diffs = compare_summaries(summary, rec.recorded_summary)
        if diffs:
            _warn("warning", "summary from the bag differs from the run's /trial/summary: "
                             + "; ".join(diffs))
            status = 1 if args.check else 0
        else:
            print("summary check: the fields recomputed from the bag equal the run's "
                  "/trial/summary", file=sys.stderr)

    if args.plots or args.animate:
        from ei_sim.bags import plots as report_plots

        written = []
        if args.plots:
            try:
                written = _staged(out, lambda d: report_plots.write_all(rec, d, args.snapshots))
            except OutputError as e:
                print(f"ei-forage: error: {e}", file=sys.stderr)
                return 1
        if args.animate:
            try:
                path, frames = _animate(report_plots, rec, args)
            except RuntimeError as e:
                return fail(str(e))
            except OSError as e:
                return fail(f"cannot write animation {args.animate}: {e.strerror or e}")
            print(f"animation: {path} ({frames} frames at {args.fps} fps)", file=sys.stderr)
        print(f"report: {out / 'summary.json'}"
              + (f" and {len(written)} pictures in {out}" if written else ""), file=sys.stderr)
    return status


def _animate(report_plots, rec, args) -> tuple[Path, int]:
    """``--animate`` with a tqdm bar of the frames written (``--progress``)."""
    import math

    from ei_sim.cli.common import progress_bar

    last = max(rec.last_tick, 0)
    every = args.every or max(1, math.ceil((last + 1) / args.max_frames))
    frames = len(range(0, last + 1, every)) + (last % every != 0)  # animate() adds the last tick
    with progress_bar(frames, "animation", args.progress, unit="frame") as bar:
        return report_plots.animate(rec, Path(args.animate), fps=args.fps, every=args.every,
                                    max_frames=args.max_frames, on_frame=lambda: bar.update(1))

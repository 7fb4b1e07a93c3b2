"""Re-make the committed figures of docs/figures/ that the docs say their commands make,
from committed runs or from the documented commands themselves (issue 32, item 4).

    .venv/bin/python scripts/make_doc_figures.py                 # all of them
    .venv/bin/python scripts/make_doc_figures.py --only scaling,density
    .venv/bin/python scripts/make_doc_figures.py --out /tmp/figs # elsewhere (a check)

* ``scaling.png`` (README, "Scale"): the headless cost per tick of the README's
  ``bench_scale.py`` transcript, the run the table under it shows (parsed from README.md).
* ``density.png`` (docs/results/solver/README.md): deliveries per robot of the solver
  world's committed Figure 2(a) sweep (``docs/results/solver/fig2a/results.csv``), in the
  project's palette (``scripts/plot_density.py``).
* ``report_arena_60s.png``, ``report_ei_q.png`` (docs/replay.md): the commands of
  docs/replay.md's block, run as written (a lockstep ROS 2 run: reproducible) in a scratch
  folder, the two pictures copied.

``tests/test_doc_figures.py`` re-makes the first two and compares them byte for byte with
the committed files.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
REPORT_BLOCK_HEAD = "ei-forage launch --robots 10 --selector ei --cost known --duration 120 --seed 3"


def _script(name: str):
    spec = importlib.util.spec_from_file_location(f"_doc_{name}", ROOT / "scripts" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def scale_rows(text: str) -> list[dict]:
    """The rows of the README's ``bench_scale.py`` transcript: robots and ms per tick."""
    block = text.split("$ .venv/bin/python scripts/bench_scale.py", 1)[1].split("```", 1)[0]
    rows = []
    for line in block.splitlines():
        parts = line.split()
        if len(parts) == 8 and parts[0].isdigit():
            rows.append({"robots": int(parts[0]), "ms": float(parts[5])})
    if not rows:
        raise SystemExit("make_doc_figures: no bench_scale rows in README.md")
    return rows


def draw_scaling(rows: list[dict], out: Path, title: str = "") -> Path:
    """ms per tick against robots, log-log, with the linear line and real time."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.6))
    ns = [r["robots"] for r in rows]
    ax.loglog(ns, [r["ms"] for r in rows], "o-", label="headless, measured")
    ax.loglog(ns, [rows[0]["ms"] * n / ns[0] for n in ns], "k:", label="linear from the first")
    ax.axhline(100.0, color="0.6", lw=0.8)
    ax.set_ylim(top=max(300.0, 2 * max(r["ms"] for r in rows)))
    ax.text(ns[0], 100.0, " real time (100 ms a tick)", va="bottom", fontsize=8, color="0.4")
    ax.set_xlabel("robots (paper density)")
    ax.set_ylabel("ms per tick")
    if title:
        ax.set_title(title, fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120, metadata={"Software": None})
    plt.close(fig)
    return out


def make_scaling(out_dir: Path) -> list[Path]:
    rows = scale_rows((ROOT / "README.md").read_text())
    return [draw_scaling(rows, out_dir / "scaling.png",
                         "default (forage) world, the README's run of 2026-12-20")]


def make_density(out_dir: Path) -> list[Path]:
    out = out_dir / "density.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    import contextlib
    import io

    with contextlib.redirect_stdout(io.StringIO()):  # its table: docs/results/solver/density.txt
        _script("plot_density").main(str(ROOT / "docs/results/solver/fig2a/results.csv"), str(out))
    return [out]


def report_commands(text: str) -> list[str]:
    """docs/replay.md's block that makes the report pictures: its ei-forage commands."""
    at = text.index(REPORT_BLOCK_HEAD)
    block = text[at:].split("```", 1)[0]
    return [c.strip() for c in re.sub(r"\\\n\s*", " ", block).splitlines()
            if c.strip().startswith("ei-forage ")]


def make_report(out_dir: Path) -> list[Path]:
    env = dict(os.environ, PATH=f"{ROOT / '.venv' / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}")
    with tempfile.TemporaryDirectory(prefix="ei_doc_figs_") as tmp:
        for c in report_commands((ROOT / "docs" / "replay.md").read_text()):
            print(f"  {c}", flush=True)
            subprocess.run(["bash", "-c", c], cwd=tmp, env=env, check=True,
                           stdout=subprocess.DEVNULL)
        out = []
        for name, dest in (("arena_60s.png", "report_arena_60s.png"), ("ei_q.png", "report_ei_q.png")):
            out_dir.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(Path(tmp) / "run_report" / name, out_dir / dest)
            out.append(out_dir / dest)
    return out


MAKERS = {"scaling": make_scaling, "density": make_density, "report": make_report}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--only", default=",".join(MAKERS), help=f"comma-separated: {','.join(MAKERS)}")
    ap.add_argument("--out", default=str(FIGURES), help="folder to write to (default docs/figures)")
    args = ap.parse_args(argv)
    names = [n for n in args.only.split(",") if n]
    unknown = [n for n in names if n not in MAKERS]
    if unknown:
        print(f"make_doc_figures: unknown figure group {unknown[0]!r}; expected {', '.join(MAKERS)}",
              file=sys.stderr)
        return 2
    for n in names:
        for path in MAKERS[n](Path(args.out)):
            print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

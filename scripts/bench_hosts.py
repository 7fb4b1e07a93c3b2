"""Benchmark: one lockstep trial with its robots on two other hosts (network namespaces,
``tests/support/netns.py``), without loss and with 5% random loss on every host, beside the same
trial on one host; the real-time factor of each, whether the result is exactly ``ei-forage
sim --json``, and the bytes that crossed the robot hosts' links per robot per second.

Needs root (``ip netns``, ``nft``).  Usage::

    sudo .venv/bin/python scripts/bench_hosts.py [--robots 39] [--duration 300] [--seed 1]
        [--modes key] [--repeat 1]

``--modes`` (comma-separated; default ``key``), the authentication of the multi-host
runs (issue 25): ``insecure``, the hosts' protocol without a MAC (``--insecure``);
``key``, the protocol as shipped, every join request, announcement and heartbeat sealed
(``--key-file``, a fresh key); ``tick``, that and a MAC computed and checked on every
per-tick message of the robots as well (observations, commands, telemetry;
``scripts/tick_mac.py``).  ``--repeat R`` runs the modes R times in alternating rounds,
so that each mode sees the same machine, and prints every run.

The simulator's host runs no robot; robots 0..N/2-1 run on host r1, the rest on r2.
Fast DDS over UDP only (``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``), static peers.  Bytes are
counted on the robot hosts' ``eth0`` (both directions) from "graph up" to "trial done",
so discovery is not in them; "per robot per second" is per simulated second (the graph
runs in lockstep, so per wall second it is that times the real-time factor).
"""

from __future__ import annotations

import argparse
import os
import re
import secrets
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

from support import netns  # noqa: E402

CLI = [sys.executable, "-m", "ei_sim.cli.main"]


def _wall(err: str) -> float:
    m = re.search(r"trial done: \d+ ticks in ([\d.]+) s", err)
    if not m:
        raise SystemExit(f"no 'trial done' line in:\n{err[-2000:]}")
    return float(m.group(1))


TICK_MAC = [sys.executable, str(ROOT / "scripts" / "tick_mac.py")]
MODES = ("insecure", "key", "tick")


def multi_host(trial: list[str], robots: int, loss: int, mode: str = "key",
               key_file: str | None = None) -> dict:
    env = dict(os.environ, FASTDDS_BUILTIN_TRANSPORTS="UDPv4", PYTHONUNBUFFERED="1")
    if mode == "insecure":
        auth, cli = ["--insecure"], CLI
    else:
        auth, cli = ["--key-file", str(key_file)], (TICK_MAC if mode == "tick" else CLI)
    half = robots // 2
    split = {"r1": f"0-{half - 1}", "r2": f"{half}-{robots - 1}"}
    domain = secrets.randbelow(233)
    with netns.Net(["sim", "r1", "r2"]) as net:
        if loss:
            for h in net.hosts:
                net.loss(h, loss)
        a = net.addr
        sim = net.popen("sim", cli + ["launch", *trial, "--remote-robots", f"0-{robots - 1}",
                                      "--domain-id", str(domain), "--peers",
                                      f"{a['r1']},{a['r2']}", "--join-timeout", "120",
                                      "--json", "-v", *auth], env)
        hosts = [net.popen(h, cli + ["robots", "--ids", ids, "--domain-id", str(domain),
                                     "--peers", a["sim"], *auth], env)
                 for h, ids in split.items()]
        netns.wait_line(sim, "graph up", 180)
        b0 = net.link_bytes("r1") + net.link_bytes("r2")
        netns.wait_line(sim, "trial done", 3600)
        b1 = net.link_bytes("r1") + net.link_bytes("r2")
        code, out, err = netns.finish(sim, 120)
        ends = [netns.finish(p, 60) for p in hosts]
        codes = [e[0] for e in ends]
        dropped = sum(net.dropped(h) for h in net.hosts) if loss else 0
    if code != 0 or any(codes):
        raise SystemExit(f"run failed: launcher {code}, robot hosts {codes}\n{err[-2000:]}")
    macs = [_mac_spent(e) for e in [err] + [e[2] for e in ends]]
    return {"wall": _wall(err), "json": out, "bytes": b1 - b0, "dropped": dropped,
            "macs": macs if all(m is not None for m in macs) else None}


def _mac_spent(err: str) -> tuple[int, float] | None:
    """``scripts/tick_mac.py``'s count of one process: (MACs, seconds)."""
    m = re.search(r"tick_mac: (\d+) MACs in ([\d.]+) s", err)
    return (int(m.group(1)), float(m.group(2))) if m else None


def single_host(trial: list[str]) -> dict:
    r = subprocess.run(CLI + ["launch", *trial, "--json", "-v"], capture_output=True, text=True,
                       timeout=3600)
    if r.returncode != 0:
        raise SystemExit(f"single-host run failed:\n{r.stderr[-2000:]}")
    return {"wall": _wall(r.stderr), "json": r.stdout}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=39)
    ap.add_argument("--duration", type=float, default=300.0, help="simulated seconds (default 300)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--selector", default="ei")
    ap.add_argument("--losses", default="0,5", help="packet loss percentages to run (default 0,5)")
    ap.add_argument("--no-single", action="store_true", help="skip the one-host run")
    ap.add_argument("--modes", default="key",
                    help="authentication of the 3-host runs: insecure, key, tick (default key)")
    ap.add_argument("--repeat", type=int, default=1, help="rounds of the modes (default 1)")
    args = ap.parse_args()
    modes = [m.strip() for m in args.modes.split(",")]
    if not modes or any(m not in MODES for m in modes) or args.repeat < 1:
        print(f"bench_hosts: --modes takes {', '.join(MODES)}; --repeat at least 1",
              file=sys.stderr)
        return 2
    why = netns.unavailable()
    if why:
        print(f"bench_hosts: cannot run: {why}", file=sys.stderr)
        return 2
    netns.remove_stale()
    trial = ["--robots", str(args.robots), "--selector", args.selector,
             "--duration", f"{args.duration:g}", "--seed", str(args.seed)]
    headless = subprocess.run(CLI + ["sim", *trial, "--json"], capture_output=True, text=True,
                              check=True).stdout
    print(f"lockstep, {args.robots} robots, {args.duration:g} s simulated "
          f"({int(round(args.duration * 10))} ticks), seed {args.seed}, selector {args.selector}")
    t0 = time.monotonic()
    if not args.no_single:
        one = single_host(trial)
        print(f"  one host (2 robot processes):       {one['wall']:7.2f} s wall, "
              f"{args.duration / one['wall']:5.1f}x real time, exact: {one['json'] == headless}")
    with tempfile.TemporaryDirectory(prefix="bench_hosts_") as tmp:
        from ei_sim.auth import write_key_file

        key_file = write_key_file(Path(tmp) / "run.key")
        rtf: dict[tuple[int, str], list[float]] = {}
        for _ in range(args.repeat):
            for loss in [int(x) for x in args.losses.split(",")]:
                for mode in modes:
                    r = multi_host(trial, args.robots, loss, mode, key_file)
                    per = r["bytes"] / args.robots / args.duration
                    extra = f", {r['dropped']} packets dropped" if loss else ""
                    rtf.setdefault((loss, mode), []).append(args.duration / r["wall"])
                    print(f"  3 hosts, {loss}% loss on every host, {mode + ':':9} "
                          f"{r['wall']:7.2f} s wall, {args.duration / r['wall']:5.1f}x real time, "
                          f"exact: {r['json'] == headless}; "
                          f"{per / 1000:.1f} kB per robot per simulated second over the links "
                          f"({per * args.duration / (args.duration * 10):.0f} B per robot per "
                          f"tick){extra}", flush=True)
                    if r["macs"]:
                        (n0, s0), *rest = r["macs"]
                        print(f"      per-tick MACs: simulator's host {n0} in {s0:.3f} s "
                              f"({100 * s0 / r['wall']:.1f}% of the wall), robot hosts "
                              + ", ".join(f"{n} in {t:.3f} s ({100 * t / r['wall']:.1f}%)"
                                          for n, t in rest), flush=True)
    if args.repeat > 1 or len(modes) > 1:
        for (loss, mode), values in sorted(rtf.items()):
            print(f"  {loss}% loss, {mode}: best {max(values):.1f}x, median "
                  f"{sorted(values)[len(values) // 2]:.1f}x real time over {len(values)} run(s)")
    print(f"  (bench wall time {time.monotonic() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

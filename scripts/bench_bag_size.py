"""Bag sizes before and after chunk compression, read back by mcap and rosbags.

Makes the bag of a headless trial (39 robots, 300 s, selector ei by default; message for
message what the recorder writes, ``tests/support/bagmaker.py``) uncompressed, as the recorders
wrote it before, then records it again through the recorders' own writer
(``ei_sim.ros.run_bag.open_run_bag``: zstd, the default) and with lz4, and reads each
back with mcap's reader and with rosbags (``AnyReader``), counting messages and
decoding the summary message.

    python scripts/bench_bag_size.py [--robots 39] [--duration 300]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _rewrite(src: Path, dst: Path, cfg, compression: str) -> float:
    from ei_msgs_py.bag import open_bag
    import ei_sim.ros.run_bag as rb

    reader = open_bag(src)
    custom = reader.metadata()["custom_data"]
    old, rb.COMPRESSION = rb.COMPRESSION, compression
    try:
        t0 = time.perf_counter()
        bag, _ = rb.open_run_bag(str(dst), custom["ei.config"], int(custom["ei.seed"]),
                                 cfg.robots, 5, int(round(cfg.world.dt * 1e9)))
        for m in reader.iter_messages():
            bag.write(m.topic, m.data, m.log_time_ns)
        bag.close()
        return time.perf_counter() - t0
    finally:
        rb.COMPRESSION = old


def _read_back(path: Path) -> tuple[int, int, str, int]:
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    with open(path, "rb") as f:
        reader = make_reader(f)
        kinds = {c.compression or "none" for c in reader.get_summary().chunk_indexes}
        n_mcap = sum(1 for _ in reader.iter_messages())
    with AnyReader([path]) as r:
        n_rosbags = r.message_count
        conn = [c for c in r.connections if c.topic == "/trial/summary"]
        (_, _, raw), = list(r.messages(connections=conn))
        delivered = json.loads(r.deserialize(raw, conn[0].msgtype).data)["pucks_delivered"]
    return n_mcap, n_rosbags, ",".join(sorted(kinds)), delivered


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--robots", type=int, default=39)
    p.add_argument("--duration", type=float, default=300.0)
    p.add_argument("--selector", default="ei")
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args()
    sys.path.insert(0, str(ROOT / "tests"))
    from support.bagmaker import make_bag

    from ei_coordination.config import TrialConfig

    cfg = replace(TrialConfig(), robots=a.robots, duration_s=a.duration,
                  selector=a.selector).validate()
    with tempfile.TemporaryDirectory() as d:
        plain = Path(d) / "plain.mcap"
        print(f"making the bag: {a.robots} robots, {a.duration:g} s, selector {a.selector}, "
              f"seed {a.seed} (headless trial encoded with the codecs) ...", flush=True)
        summary = make_bag(plain, cfg, a.seed, chunk_size=768 * 1024)
        size0 = plain.stat().st_size
        rows = [("none (before)", plain, 0.0)]
        for comp in ("zstd", "lz4"):
            out = Path(d) / f"{comp}.mcap"
            rows.append((comp + (" (default)" if comp == "zstd" else ""), out,
                         _rewrite(plain, out, cfg, comp)))
        print(f"{'compression':>15} {'MB':>8} {'ratio':>6} {'write s':>8} {'mcap msgs':>10} "
              f"{'rosbags msgs':>12}  chunks  summary delivered")
        for name, path, secs in rows:
            size = path.stat().st_size
            n_mcap, n_rb, kinds, delivered = _read_back(path)
            print(f"{name:>15} {size / 1e6:8.1f} {size0 / size:6.2f} {secs:8.1f} {n_mcap:10d} "
                  f"{n_rb:12d}  {kinds:>6}  {delivered} (run: {summary['pucks_delivered']})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

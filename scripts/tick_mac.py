#!/usr/bin/env python3
"""``ei-forage`` with a MAC on every per-tick message of the robots, for the measurement of
issue 25 (``scripts/bench_hosts.py --modes ...,tick``; docs/benchmarks.md): HMAC-SHA256,
under the run's key, of each observation, command and telemetry message's bytes with the
run token and the message's tick, computed where it is encoded (the sender's seal) and
computed again and compared where it is decoded (the receiver's check), exactly the work
the shipped protocol's :func:`ei_sim.auth.mac` does per message.  The 32-byte tag itself
is not put on the wire (the messages' layouts stay the project's); that is 64 bytes per
robot per tick, about 5 % of what crosses a robot host's link (docs/hosts.md).  Not part
of the project's run path: a benchmark's wrapper.

Usage: ``python scripts/tick_mac.py SUBCOMMAND ...`` (the arguments of ``ei-forage``); at
exit it says on stderr how many MACs the process computed and the time they took
(``tick_mac: N MACs in S s``), which ``bench_hosts.py`` reports beside the run's wall.
"""

from __future__ import annotations

import atexit
import hmac
import os
import sys
import time


def _key() -> bytes:
    path = os.environ.get("EI_FORAGING_KEY_FILE")
    if path:
        from ei_sim.auth import load_key

        return load_key(path)
    return bytes(32)


#: MACs computed in this process and the time they took (said at exit, on stderr)
SPENT = {"macs": 0, "s": 0.0}


def _say_spent() -> None:
    print(f"tick_mac: {SPENT['macs']} MACs in {SPENT['s']:.3f} s", file=sys.stderr, flush=True)


def install(key: bytes) -> None:
    """Wrap the codecs the simulator and robot nodes call (by module attribute)."""
    from ei_msgs_py import codecs

    def tag(data: bytes, token: int, n: int) -> bytes:
        t0 = time.perf_counter()
        head = int(token).to_bytes(8, "big") + int(n).to_bytes(8, "big", signed=True)
        out = hmac.digest(key, head + bytes(data), "sha256")
        SPENT["s"] += time.perf_counter() - t0
        SPENT["macs"] += 1
        return out

    def check(data: bytes, token: int, n: int) -> None:
        got = tag(data, token, n)
        hmac.compare_digest(got, got)  # the comparison a carried tag would cost

    enc_obs, enc_cmd, enc_tel = (codecs.encode_observations, codecs.encode_command,
                                 codecs.encode_telemetry)
    obs_values, dec_cmd, dec_tel = (codecs.observation_values, codecs.decode_command,
                                    codecs.decode_telemetry)

    def encode_observations(obs, *a, token: int = 0, **kw):
        msgs = enc_obs(obs, *a, token=token, **kw)
        for m in msgs:
            tag(m, token, obs.tick)
        return msgs

    def encode_command(cmd, row, stamp_ns, frame_id, token=0):
        data = enc_cmd(cmd, row, stamp_ns, frame_id, token)
        tag(data, token, stamp_ns)
        return data

    def encode_telemetry(robot, tick, events, **kw):
        data = enc_tel(robot, tick, events, **kw)
        tag(data, kw.get("token", 0), tick)
        return data

    def observation_values(data):
        out = obs_values(data)
        token, _ = codecs.values_flags(out[0])
        check(data, token, int(out[0][codecs.OBS_TICK]))
        return out

    def decode_command(data):
        out = dec_cmd(data)
        check(data, getattr(out, "token", 0), getattr(out, "stamp_ns", 0))
        return out

    def decode_telemetry(data):
        out = dec_tel(data)
        check(data, out.token, out.tick)
        return out

    codecs.encode_observations, codecs.encode_command = encode_observations, encode_command
    codecs.encode_telemetry, codecs.observation_values = encode_telemetry, observation_values
    codecs.decode_command, codecs.decode_telemetry = decode_command, decode_telemetry


def main() -> int:
    install(_key())
    atexit.register(_say_spent)
    from ei_sim.cli.main import main as cli

    return cli(sys.argv[1:])


if __name__ == "__main__":
    raise SystemExit(main())

"""``ei-forage robots`` that loses, once each, the three messages the join hangs on: the
first trial announcement it hears, its first join request, and the first announcement
that answers it (each said on stderr, "lossy: ...", when it happens).  For
tests/test_hosts.py: a host that misses any of them must still join.

Usage: python tests/support/lossy_host.py robots --ids ... (the command's own flags)."""

from __future__ import annotations

import sys

from ei_msgs_py import codecs
from ei_sim import auth
from ei_sim import hosts as proto
import ei_sim.ros.hosts as H


def _say(text: str) -> None:
    print(f"lossy: {text}", file=sys.stderr, flush=True)


_config, _send = H.RobotHostNode._on_config, H.RobotHostNode._send_request
lost: set[str] = set()


def _answers(node, data: bytes) -> bool:
    try:
        env = auth.Envelope.from_json(codecs.decode_string(data))
        return proto.TrialAnnouncement.from_json(env.body).reply_to(node.nonce) != (None, None)
    except (ValueError, codecs.CodecError):
        return False


def on_config(self, data: bytes) -> None:
    if "announcement" not in lost:
        lost.add("announcement")
        _say("lost the first announcement")
        return
    if "answer" not in lost and _answers(self, data):
        lost.add("answer")
        _say("lost the first announcement that answers this host")
        return
    _config(self, data)


def send_request(self, token: int) -> None:
    if "request" not in lost:
        lost.add("request")
        _say("lost the first join request")
        return
    _send(self, token)


H.RobotHostNode._on_config = on_config
H.RobotHostNode._send_request = send_request

if __name__ == "__main__":
    from ei_sim.cli.main import main

    sys.exit(main(sys.argv[1:]))

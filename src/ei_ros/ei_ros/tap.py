"""Taps on a node: see every message it publishes and receives on some topics, before it
goes on, without touching the node's code.  The live server (``--foxglove``) and the
composed recorder (``launch --recorder composed``) tap the simulator node this way: its
process already holds every byte of the run, so neither needs a DDS reader of its own.
"""

from __future__ import annotations

from typing import Callable, Container

__all__ = ["pad4", "tap_node"]

Tee = Callable[[Callable[[bytes], object], str, bool], Callable[[bytes], object]]


def pad4(data) -> bytes:
    """The bytes as subscribers (and a bag) receive them: rmw_fastrtps pads a serialized
    payload with zeros to a multiple of 4 bytes."""
    data = bytes(data)
    return data + b"\0" * (-len(data) % 4) if len(data) % 4 else data


def tap_node(node, wanted: Container[str], tee: Tee):
    """Replace each publisher's ``publish`` and each raw subscription's callback on a
    ``wanted`` topic by ``tee(original, topic, published)``.  Call it before the node is
    added to an executor.  Returns the node."""
    for pub in list(node.publishers):
        if pub.topic_name in wanted:
            pub.publish = tee(pub.publish, pub.topic_name, True)
    for sub in list(node.subscriptions):
        if sub.topic_name in wanted:
            sub.callback = tee(sub.callback, sub.topic_name, False)
    return node

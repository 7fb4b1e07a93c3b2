"""The composed recorder (``launch --record FILE --recorder composed``): the run's bag made
from what the simulator's process already holds, with no DDS reader of its own, as a
rosbag2 recorder composed into the simulator's component container would make it.

The simulator node publishes every world topic and subscribes to every robot's command
and telemetry, so its process already holds every byte of the run: this recorder taps
the node (:func:`ei_ros.tap.tap_node`) and hands each message, as it is published or
received, to a **writer process** (``python -m ei_sim.ros.composed_recorder``) through a
pipe, a tick's messages in one write.  The writer makes the bag the recorder process
makes: the same topics, schemas, QoS metadata, custom data and log times
(:func:`ei_sim.ros.run_bag.open_run_bag`, ``LogClock``), published bytes padded as
rmw_fastrtps pads them (``tap.pad4``), so a reader cannot tell them apart (a test holds
the two bags of one lockstep run equal message by message).

Why a writer process and not the writing in the simulator's: the simulator's process is
the lockstep run's critical path, and the MCAP writer costs about 7 us of Python a
message (some 80 a tick at 39 robots, a sixth of the process's work); the tap costs it
under a microsecond a message, and the writing overlaps with the simulation on another
core.  The pipe is the back-pressure: a writer that falls behind fills it and the
simulator's next write waits, so nothing is ever dropped.  And the bag survives the
launcher: when the pipe's write end closes for any reason (the run's end, a Ctrl-C, a
``kill -9`` of the launcher) the writer reads the end of its input and finishes the bag,
complete and indexed.  A writer that dies (a full disk) ends the recording, not the run:
the launcher warns and exits 3, as for the recorder process.
"""

from __future__ import annotations

import argparse
import fcntl
import os
import struct
import subprocess
import sys

from ei_msgs_py import topics

from ei_ros.tap import pad4, tap_node

__all__ = ["ComposedRecorder", "main"]

#: one message on the pipe: topic index, flags (bit 0: published, padded as sent), length
_HEAD = struct.Struct("<IBI")
PUBLISHED = 1
PIPE_SIZE = 1 << 20  # the pipe's buffer (Linux's F_SETPIPE_SZ; 64 KiB by default)
_F_SETPIPE_SZ = 1031
MAX_BATCH = 4096  # messages held before a write, besides the write at each /clock
READY_TIMEOUT_S = 30.0


class ComposedRecorder:
    """The simulator's side: start the writer, tap the node, close at the end."""

    def __init__(self, cfg, seed: int, path: str, marker_every: int, config_text: str,
                 period_ns: int, env: dict[str, str] | None = None):
        self._names = [s.name for s in topics.run_topics(cfg.robots, marker_every)]
        self._index = {name: i for i, name in enumerate(self._names)}
        read, self._fd = os.pipe()
        try:
            fcntl.fcntl(self._fd, _F_SETPIPE_SZ, PIPE_SIZE)
        except OSError:  # a smaller limit (/proc/sys/fs/pipe-max-size): the default then
            pass
        cmd = [sys.executable, "-m", "ei_sim.ros.composed_recorder", "--path", str(path),
               "--config", config_text, "--seed", str(seed), "--robots", str(cfg.robots),
               "--marker-every", str(marker_every), "--period-ns", str(period_ns)]
        # its own session: a terminal's Ctrl-C reaches the launcher only, which closes the pipe
        self.proc = subprocess.Popen(cmd, stdin=read, stdout=subprocess.PIPE, env=env,
                                     start_new_session=True, text=True)
        os.close(read)
        self._parts: list[bytes] = []
        self.sent = 0  # messages handed to the writer
        self.lost: str | None = None  # why the writer stopped taking messages, if it did

    def wait_ready(self) -> None:
        """Wait for the writer to have opened the bag; ConfigError (its line) if it could
        not.  Call it before the trial's first tick."""
        from ei_coordination.config import ConfigError

        line = self.proc.stdout.readline().strip()
        if line != "ready":
            self.proc.wait(READY_TIMEOUT_S)
            raise ConfigError(line or f"the bag writer exited with status {self.proc.returncode}")

    def tap_node(self, node):
        """Record what ``node`` publishes and receives on the run's topics."""
        return tap_node(node, self._index, self._tee)

    def _tee(self, then, topic: str, published: bool):
        index, flags = self._index[topic], PUBLISHED if published else 0
        parts, head = self._parts, _HEAD.pack
        tick_end = published and topic == topics.CLOCK  # a tick's messages are out: write them

        def tee(data):
            if isinstance(data, (bytes, bytearray, memoryview)) and self.lost is None:
                data_ = bytes(data)
                parts.append(head(index, flags, len(data_)))
                parts.append(data_)
                if tick_end or len(parts) >= 2 * MAX_BATCH:
                    self.flush()
            return then(data)
        return tee

    def flush(self) -> None:
        """Hand the messages held to the writer (blocks while its pipe is full)."""
        if not self._parts or self.lost is not None:
            return
        view = memoryview(b"".join(self._parts))
        self.sent += len(self._parts) // 2
        self._parts.clear()
        try:
            while view:
                view = view[os.write(self._fd, view):]
        except OSError as e:  # BrokenPipeError: the writer is gone
            self.lost = f"the bag writer stopped ({e.strerror or e})"

    def close(self, timeout_s: float = 15.0) -> int | None:
        """Flush, close the pipe (the writer finishes the bag) and wait for the writer;
        its exit status (None if it had to be killed).  Idempotent."""
        if self._fd is not None:
            self.flush()
            os.close(self._fd)
            self._fd = None
        try:
            self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            return None
        finally:
            self.proc.stdout.close()
        if self.proc.returncode != 0 and self.lost is None:
            self.lost = f"the bag writer exited with status {self.proc.returncode}"
        return self.proc.returncode


def main(argv: list[str] | None = None) -> int:
    """The writer process: the bag from the messages on standard input, closed at its end."""
    import signal

    from ei_coordination.config import ConfigError

    from ei_sim.ros.run_bag import LogClock, open_run_bag

    p = argparse.ArgumentParser(prog="composed_recorder", description=main.__doc__)
    for flag in ("--path", "--config"):
        p.add_argument(flag, required=True)
    for flag in ("--seed", "--robots", "--marker-every", "--period-ns"):
        p.add_argument(flag, type=int, required=True)
    args = p.parse_args(argv)
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))  # finish the bag, then exit
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the launcher decides when it ends
    try:
        bag, stamps = open_run_bag(args.path, args.config, args.seed, args.robots,
                                   args.marker_every, args.period_ns)
    except ConfigError as e:
        print(f"composed recorder: {e}", flush=True)
        return 2
    print("ready", flush=True)
    names = [s.name for s in topics.run_topics(args.robots, args.marker_every)]
    clock = LogClock()
    source = os.fdopen(0, "rb", buffering=PIPE_SIZE)
    try:
        while not stop:
            head = source.read(_HEAD.size)
            if len(head) < _HEAD.size:
                break  # the end of the input: the run is over (or the launcher gone)
            index, flags, n = _HEAD.unpack(head)
            data = source.read(n)
            if index >= len(names) or len(data) < n:
                break  # a cut message: the launcher died mid-write
            if flags & PUBLISHED:
                data = pad4(data)
            topic = names[index]
            bag.write(topic, data, clock.time_of(stamps[topic], data))
    finally:
        bag.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

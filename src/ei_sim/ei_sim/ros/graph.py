"""The graph of one trial inside one process: the parameters each node is given, and
:class:`InProcessRun` (simulator, robots and recorder as nodes of one process on one
executor), the composition the integration tests use.
"""

from __future__ import annotations

import secrets

from ei_coordination.ros.parameters import trial_parameters
from ei_msgs_py.codecs import MAX_RUN_TOKEN
from ei_ros.process import RosProcess

__all__ = ["InProcessRun", "recorder_parameters", "robot_parameters", "sim_parameters"]


# ------------------------------------------------------------- one process


def sim_parameters(cfg, seed: int, *, mode: str = "lockstep", record: bool = False,
                   dead_timeout_s: float = 10.0, graph_timeout_s: float = 60.0,
                   marker_every: int = 5, run_token: int = 0) -> list:
    from rclpy.parameter import Parameter

    return trial_parameters(cfg, seed, run_token) + [
        Parameter("mode", value=mode), Parameter("wait_for_recorder", value=bool(record)),
        Parameter("dead_timeout_s", value=float(dead_timeout_s)),
        Parameter("final_timeout_s", value=float(dead_timeout_s)),
        Parameter("graph_timeout_s", value=float(graph_timeout_s)),
        Parameter("marker_every", value=int(marker_every))]


def recorder_parameters(cfg, seed: int, path: str, marker_every: int = 5) -> list:
    from rclpy.parameter import Parameter

    return trial_parameters(cfg, seed) + [Parameter("path", value=str(path)),
                                          Parameter("marker_every", value=int(marker_every))]


def robot_parameters(cfg, seed: int, sim_time: bool = True, run_token: int = 0) -> list:
    from rclpy.parameter import Parameter

    return trial_parameters(cfg, seed, run_token) + [Parameter("use_sim_time", value=bool(sim_time))]


class InProcessRun:
    """Simulator, robots and (optionally) the recorder as nodes of one process, on one
    executor: the composition the integration tests use.  Use as a context manager;
    :meth:`run` spins until the trial is done (and the bag closed)."""

    def __init__(self, cfg, seed: int, *, mode: str = "lockstep", record: str | None = None,
                 executor: str = "events", domain_id: int | None = None, sim_time: bool = True,
                 dead_timeout_s: float = 10.0, robot_ids=None):
        from ei_coordination.ros.robot_node import RobotNode

        from ei_sim.ros.recorder_node import RecorderNode
        from ei_sim.ros.sim_node import SimNode

        # no signal handling of its own: it runs inside a test or another process
        self.process = RosProcess("in-process graph", domain_id=domain_id, executor=executor,
                                  handle_signals=False).__enter__()
        self.context = self.process.context
        self.run_token = secrets.randbelow(MAX_RUN_TOKEN)  # a launcher's, as in a launched run
        try:
            self.sim = self.process.add(SimNode(parameter_overrides=sim_parameters(
                cfg, seed, mode=mode, record=record is not None, dead_timeout_s=dead_timeout_s,
                run_token=self.run_token), context=self.context))
            ids = range(cfg.robots) if robot_ids is None else robot_ids
            self.robots = [self.process.add(RobotNode(i, parameter_overrides=robot_parameters(
                cfg, seed, sim_time, self.run_token), context=self.context)) for i in ids]
            self.recorder = None
            if record is not None:
                self.recorder = RecorderNode(parameter_overrides=recorder_parameters(cfg, seed, record),
                                             context=self.context)
                self.process.add(self.recorder, finish=self.recorder.close)
        except BaseException:
            self.close()
            raise

    def run(self, timeout: float | None = None) -> bool:
        return self.process.spin(
            lambda: self.sim.finished and (self.recorder is None or self.recorder.done),
            timeout=timeout, step=0.05)

    @property
    def executor(self):
        return self.process.executor

    def close(self) -> None:
        if self.process is not None:
            self.process.__exit__(None, None, None)
            self.process = None

    def __enter__(self) -> "InProcessRun":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

"""Reading a recorded run back: :mod:`.summary` rebuilds a trial's summary from its bag (and
compares it with the one the simulator wrote), :mod:`.report` is ``ei-forage report``,
:mod:`.plots` draws its figures and animation (imported only when drawing).  No rclpy."""

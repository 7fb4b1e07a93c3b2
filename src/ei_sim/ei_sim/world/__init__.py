"""The simulated world and the headless trial, the pure core of the simulator.

:mod:`.solver` is the pymunk arena (robots, pucks, home, fuel; the first, solver-contact
world model, and the base class), :mod:`.teambots` the TeamBots world model (its
cancel-the-move contacts, squiggle pucks and gripper), :mod:`.sensing` what each robot's
sensors see, :mod:`.runner` the headless trial (every robot's controller in one loop),
:mod:`.summary` a trial's summary, :mod:`.schedule` when the simulator node steps
the world (lockstep, realtime, recorder back-pressure) as a pure state machine, :mod:`.models`
the world models by name.  No rclpy: the ROS shell is :mod:`ei_sim.ros`.
"""

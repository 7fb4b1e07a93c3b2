"""ei_coordination: the robot's pure core (fsm, detector, methods, ei, learning, selectors,
controller: observation -> command), the game analysis (:mod:`.game`) and the robot
node's shell (:mod:`.ros`)."""

from ei_coordination import kernel_cache

kernel_cache.configure()  # before any compiled kernel is decorated (see kernel_cache)

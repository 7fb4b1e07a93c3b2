"""ei_coordination: the robot's pure core (fsm, detector, methods, ei, learning, selectors,
controller: observation -> command) and the robot node's shell (:mod:`.ros`).  The
offline game analysis of Section V is an experiment: :mod:`ei_sim.experiments.game`."""

from ei_coordination import kernel_cache, numba_startup

kernel_cache.configure()  # before any compiled kernel is decorated (see kernel_cache)
numba_startup.install()  # numba starts without coverage and scipy.linalg (see numba_startup)

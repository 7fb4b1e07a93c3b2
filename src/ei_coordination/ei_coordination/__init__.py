"""ei_coordination package: the robot's pure core (and the robot node's shell)."""

from . import kernel_cache

kernel_cache.configure()  # before any compiled kernel is decorated (see kernel_cache)

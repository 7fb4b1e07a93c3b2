"""ei_sim package: the world, the headless runner, the simulator's nodes and the CLI."""

import ei_coordination  # noqa: F401  - sets up numba's kernel cache before our kernels

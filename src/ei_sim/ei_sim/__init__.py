"""ei_sim: :mod:`.world` (the pymunk arena, its world models, sensing, the headless
trial; core), :mod:`.ros` (the simulator, recorder, robot containers, launcher and replay
as ROS 2 shells), :mod:`.experiments` (sweeps, analysis, ACIM training), :mod:`.bags`
(reading a run back) and :mod:`.cli` (``ei-forage``)."""

import ei_coordination  # noqa: F401  - sets up numba's kernel cache before our kernels

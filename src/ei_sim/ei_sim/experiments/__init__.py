"""Batches of trials: :mod:`.spec` (declarative sweep specs and the shipped presets),
:mod:`.sweep` (running them in parallel into a resumable results table),
:mod:`.analyze` (the paper's Figure-2 statistics, plots and report) and
:mod:`.acim_train` (learning ACIM's thresholds offline).  Headless: no rclpy."""

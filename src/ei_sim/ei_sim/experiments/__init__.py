"""Batches of trials: :mod:`.spec` (declarative sweep specs and the shipped presets),
:mod:`.sweep` (running them in parallel into a resumable results table),
:mod:`.analyze` (the paper's Figure-2 statistics, plots and report), :mod:`.regime` (how
much a sweep's robots coordinate), :mod:`.acim_train` (learning ACIM's thresholds
offline) and :mod:`.game` (the paper's Section V: matrix games of EI payoffs, from a
user's matrix or a run's conflict events).  Headless: no rclpy."""

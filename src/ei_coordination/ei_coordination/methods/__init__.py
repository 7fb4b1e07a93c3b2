"""The spatial-coordination methods: one module a method, each registering itself.

* :mod:`.registry`: what a method module provides (``register``) and the table every
  other one derives from;
* :mod:`.noise`, :mod:`.aggression`, :mod:`.repel`: the paper's three;
* :mod:`.core`: what every method shares (memory record, parameters, the per-tick
  kernels ``advance_one`` / ``command_one`` / ``command_kernel``, ``begin``);
* :mod:`.dispatch`: the compiled switch over the registered methods (a chain of inlined
  closures).

This package's ``__init__`` imports only the registry, so that the config can read the
methods' fuel rates without building the kernels; a plugin writes
``from ei_coordination.methods import register``.
"""

from ei_coordination.methods.registry import MethodSpec, register

__all__ = ["MethodSpec", "register"]

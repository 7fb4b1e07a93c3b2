"""The paper's Section V, offline: EI as the payoff of a matrix game between two robots.

:mod:`.matrix` builds the games (symmetric and general), finds their equilibria (nashpy,
with bounded support enumeration) and checks the paper's claims about them;
:mod:`.matching` runs a population of EI learners matched at random, to show their
convergence to an equilibrium; :mod:`.empirical` builds the games from the conflict
events of real trials (events files and bags); :mod:`.plots` draws them (imported only
when drawing).  Pure: no rclpy, no message packages.  The command line is
:mod:`ei_sim.cli.game`.
"""

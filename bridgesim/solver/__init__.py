"""The coupled solver: the numba kernel, its Python driver and the stationary start.

- :mod:`.kernel`: one structural step of bridge, vehicles and aerodynamics (numba);
- :mod:`.coupling`: :class:`~.coupling.CoupledRun`, which sets up and drives the kernel;
- :mod:`.static_start`: the deck's mean state under the mean wind, to start from.
"""

"""Compiled kernels of the event-driven engine (numba; arrays in, status codes out).

Modules: :mod:`._jit` (the one jit wrapper), :mod:`.collision` (scalar
collision-time solvers and collision rules), :mod:`.heap` (event queue),
:mod:`.engine` (cell lists, prediction, the event loop, bath kicks),
:mod:`.initial` (random sequential addition).
"""

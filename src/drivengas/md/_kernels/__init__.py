"""Compiled kernels of the event-driven engine (numba; arrays in, status codes out).

Modules: :mod:`._jit` (the one jit wrapper and its cache), :mod:`.layout`
(every array, index, column and status code the kernels share, declared
once), :mod:`.engine` (the event loop), :mod:`.cells` (cell lists and
crossings), :mod:`.predict` (a particle's next candidate and crossing),
:mod:`.bath` (kicks and the O(N) rebuild), :mod:`.hints` (cache hints at
large N), :mod:`.calendar` and :mod:`.heap` (event queues), :mod:`.links`
(the lists through the particle rows), :mod:`.collision` (scalar
collision-time solvers and collision rules), :mod:`.pcg64` (the bath's
random numbers), :mod:`.initial` (random sequential addition).
"""

"""Compiled kernels of the theory (numba; arrays in, arrays filled).

Modules: :mod:`._jit` (the jit wrapper), :mod:`.structure` (M(k), C(k), the
closed-form S(k) and the integrand G(k) on a grid), :mod:`.pressure` (the
Chebyshev table of p(l)), :mod:`.surface` (free lengths and the surface
integral of the force).
"""

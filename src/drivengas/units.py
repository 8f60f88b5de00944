"""Reduced units of drivengas: R = m = 1, energies in T_MF.

Contract: every length is in units of the gas-disk radius R, every mass in
the disk mass m, every energy (temperature, with k_B = 1) in the mean-field
steady temperature T_MF of :func:`drivengas.theory.enskog.t_mf`.  Derived:

=============  ==========================  ===============================
quantity       unit                        note
=============  ==========================  ===============================
time           R sqrt(m / T_MF)
velocity       sqrt(T_MF / m)
force          T_MF / R                    the paper's unit for F
pressure       T_MF / R^2                  2D: force per length
noise Gamma    m^(1/2) T_MF^(3/2) / R      <xi xi> = 2 Gamma delta(t)
wave number    1 / R
=============  ==========================  ===============================

In these units the noise strength of a state point is fixed by T_MF = 1:
Gamma = :func:`drivengas.theory.enskog.noise_for_temperature` (phi, alpha, 1).
A simulation that is given another Gamma reports its T_MF in its own energy
unit and its forces in T_MF / R.
"""

from __future__ import annotations

LENGTH = "R"
MASS = "m"
ENERGY = "T_MF"
TIME = "R sqrt(m/T_MF)"
VELOCITY = "sqrt(T_MF/m)"
FORCE = "T_MF/R"
PRESSURE = "T_MF/R^2"
NOISE = "m^(1/2) T_MF^(3/2)/R"
WAVE_NUMBER = "1/R"

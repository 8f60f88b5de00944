"""Static structure factors of a particle configuration on the box's wave vectors.

Contract: :class:`StructureFactorAccumulator` collects samples of the
fluctuating fields' Fourier modes in a 2D or 3D periodic box and returns
S_nn, S_nT, S_TT, S_par (v_l) and S_perp (v_t) binned in shells of |k|,
with errors, directly comparable with
:func:`drivengas.theory.figures.structure_factor_curves` (in 3D with the
theory's S(k) at ``dimensions=3``).

Definitions (``Eq:StructDef``, S = <delta a(k) delta b(-k)> / V, V = Lx Ly,
or Lx Ly Lz in three dimensions):

    delta n(k)  = sum_j exp(-i k.r_j)                              (k != 0)
    delta T(k)  = sum_j (T_j - T) exp(-i k.r_j) / n,   T_j = m |c_j|^2 / D
    delta v(k)  = sum_j c_j exp(-i k.r_j) / n,         c_j = v_j - <v>

with D = 2 or 3 the dimension, T = <T_j> the sample's kinetic temperature
and n = N / V; v_l = khat . delta v, v_t = khat x delta v (in 3D the mean
of |e_1 . delta v|^2 and |e_2 . delta v|^2 over two unit vectors e_1, e_2
across khat: S_tt is per transverse component, as the theory's).  These
are the linearised microscopic fields: an ideal gas gives S_nn = n,
S_TT = 2 T^2 / (D n), S_par = S_perp = T / (n m), the values the theory
reaches as k -> infinity (with n / g'(n) for S_nn of hard disks or spheres).
Wave vectors are k = 2 pi (i / Lx, j / Ly) (2 pi (i / Lx, j / Ly, l / Lz)
in 3D), one of each pair +-k.  The
results are connected correlations, <|delta a|^2> - |<delta a>|^2: fixed
intruders make <delta n(k)> nonzero, a static modulation that the theory
of the homogeneous gas does not describe (it is stored as ``*_static``).
"""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike
from threadpoolctl import ThreadpoolController

from drivengas.analysis.statistics import block_average

FIELDS = ("nn", "nT", "TT", "ll", "tt")
MODE_BLOCK = 8192
"""Particles per block of the Fourier sums in :meth:`StructureFactorAccumulator.modes`."""


@functools.cache
def _blas() -> ThreadpoolController:
    """The process's BLAS libraries, found once (threadpoolctl inspects the loaded libraries)."""
    return ThreadpoolController()


def _one_blas_thread() -> Any:
    """A context in which BLAS runs on one thread: the Fourier sums' bits must not depend on it.

    A matrix product summed over the particles on two threads adds them in
    another order than on one (OpenBLAS splits the work by thread count),
    so the last bits of every S(k) would depend on ``OPENBLAS_NUM_THREADS``:
    a run checkpointed in one environment and resumed in another (a laptop,
    then a sweep's worker, which runs on one) would not continue bit for
    bit.  On one thread the sums are the same in every environment.
    """
    return _blas().limit(limits=1, user_api="blas")


def box_wave_vectors(lx: float, ly: float, k_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Integer mode indices (i, j) with 0 < |k| <= k_max, one of each +-k pair.

    Returns
    -------
    i, j : numpy.ndarray of int
        k = 2 pi (i / lx, j / ly), with j > 0, or j = 0 and i > 0.
    """
    i_max, j_max = int(k_max * lx / (2 * np.pi)), int(k_max * ly / (2 * np.pi))
    grid_i, grid_j = np.meshgrid(
        np.arange(-i_max, i_max + 1), np.arange(0, j_max + 1), indexing="ij"
    )
    i, j = grid_i.ravel(), grid_j.ravel()
    k = 2 * np.pi * np.hypot(i / lx, j / ly)
    keep = ((j > 0) | (i > 0)) & (k <= k_max)
    return i[keep], j[keep]


def box_wave_vectors_3d(
    lx: float, ly: float, lz: float, k_max: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integer mode indices (i, j, l) with 0 < |k| <= k_max in a 3D box, one of each +-k pair.

    Returns
    -------
    i, j, l : numpy.ndarray of int
        k = 2 pi (i / lx, j / ly, l / lz), with l > 0, or l = 0 and j > 0, or
        l = j = 0 and i > 0.
    """
    top = [int(k_max * side / (2 * np.pi)) for side in (lx, ly, lz)]
    grid_i, grid_j, grid_l = np.meshgrid(
        np.arange(-top[0], top[0] + 1),
        np.arange(-top[1], top[1] + 1),
        np.arange(0, top[2] + 1),
        indexing="ij",
    )
    i, j, l = grid_i.ravel(), grid_j.ravel(), grid_l.ravel()
    k = 2 * np.pi * np.sqrt((i / lx) ** 2 + (j / ly) ** 2 + (l / lz) ** 2)
    keep = ((l > 0) | ((l == 0) & ((j > 0) | ((j == 0) & (i > 0))))) & (k <= k_max)
    return i[keep], j[keep], l[keep]


def transverse_basis(khat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors e_1, e_2 across each row of ``khat`` ((n, 3)): (khat, e_1, e_2) right-handed.

    e_1 = z x khat / |z x khat| (x x khat where khat is along z), e_2 = khat x e_1.
    """
    axis = np.zeros_like(khat)
    along_z = np.hypot(khat[:, 0], khat[:, 1]) < 1e-12
    axis[~along_z, 2] = 1.0
    axis[along_z, 0] = 1.0
    e1 = np.cross(axis, khat)
    e1 /= np.linalg.norm(e1, axis=1)[:, None]
    return e1, np.cross(khat, e1)


def _phase_table(base: np.ndarray, lowest: int, highest: int) -> np.ndarray:
    """Columns base**lowest ... base**highest (lowest <= 0 <= highest) of unit complex numbers.

    Running products from the power 0 outwards, conj(base) for the negative
    powers: 1e-14 from exp(-i m k r) after the ~30 powers of k_max = 1 / R
    in a box of 200 R, and 7 x faster than a complex exp per entry.
    """
    table = np.empty((base.size, highest - lowest + 1), dtype=complex)
    zero = -lowest
    table[:, zero] = 1.0
    parts = [(table[:, zero + 1 :], base)]
    if zero > 0:  # the negative powers, column zero - 1 down to column 0
        parts.append((table[:, zero - 1 :: -1], np.conj(base)))
    for part, factor in parts:
        if part.shape[1]:
            part[...] = factor[:, None]
            np.multiply.accumulate(part, axis=1, out=part)
    return table


class StructureFactorAccumulator:
    """Accumulate S(k) samples; read binned results with :meth:`to_dataset`.

    Parameters
    ----------
    lx, ly : float
        Box sides [R].
    k_max : float
        Largest |k| kept [1/R].
    m : float, default 1
        Particle mass.
    lz : float, optional
        The third side [R] of a three-dimensional box (None: a 2D box).
    """

    # the two-dimensional defaults of what earlier accumulators lack when unpickled
    lz: float | None = None
    dimensions: int = 2
    _names: str = "nTlt"

    def __init__(
        self, lx: float, ly: float, k_max: float, m: float = 1.0, *, lz: float | None = None
    ) -> None:
        sides = (lx, ly) if lz is None else (lx, ly, lz)
        if not k_max >= 2 * np.pi / max(sides):
            raise ValueError(
                f"k_max = {k_max:g} is below the smallest box mode {2 * np.pi / max(sides):g}"
            )
        self.lx, self.ly, self.m = float(lx), float(ly), float(m)
        self.lz = None if lz is None else float(lz)
        self.dimensions = len(sides)
        if lz is None:
            self.i, self.j = box_wave_vectors(lx, ly, k_max)
            self.k_vectors = 2 * np.pi * np.column_stack((self.i / lx, self.j / ly))
            self.k = np.hypot(self.k_vectors[:, 0], self.k_vectors[:, 1])
        else:
            self.i, self.j, self.l = box_wave_vectors_3d(lx, ly, lz, k_max)
            self.k_vectors = 2 * np.pi * np.column_stack((self.i / lx, self.j / ly, self.l / lz))
            self.k = np.linalg.norm(self.k_vectors, axis=1)
        # Shells a quarter of the smallest mode wide: on a square box the first ones hold
        # one exact |k| each (1, sqrt 2, 2, sqrt 5, ... times 2 pi / L), where S(k) varies most.
        width = 0.25 * 2 * np.pi / max(sides)
        self.shell = np.rint(self.k / width).astype(int)
        self.shells, self._shell_index = np.unique(self.shell, return_inverse=True)
        self._count = np.bincount(self._shell_index)
        self._samples: list[np.ndarray] = []
        self._names = "nTlt" if lz is None else "nTltu"
        self._mode_sums = {name: np.zeros(self.k.size, dtype=complex) for name in self._names}

    @property
    def volume(self) -> float:
        """Lx Ly [R^2], or Lx Ly Lz [R^3] in three dimensions."""
        return self.lx * self.ly if self.lz is None else self.lx * self.ly * self.lz

    def modes(self, positions: ArrayLike, velocities: ArrayLike) -> dict[str, np.ndarray]:
        """Fourier modes delta n, delta T, v_l, v_t (and in 3D v_u) of one sample at each k.

        In three dimensions ``t`` and ``u`` are the components along e_1 and e_2
        of :func:`transverse_basis`.
        """
        r = np.asarray(positions, dtype=float)
        v = np.asarray(velocities, dtype=float)
        if r.ndim != 2 or r.shape[1] != self.dimensions or v.shape != r.shape:
            raise ValueError(
                f"positions {r.shape} and velocities {v.shape} must both be (N, {self.dimensions})"
            )
        with _one_blas_thread():
            if self.dimensions == 3:
                return self._modes_3d(r, v)
            return self._modes_2d(r, v)

    def _modes_2d(self, r: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
        """:meth:`modes` of a 2D sample: exp(-i k.r) = e_x e_y, one matrix product."""
        N = r.shape[0]
        n = N / (self.lx * self.ly)
        c = v - v.mean(axis=0)
        e = 0.5 * self.m * np.sum(c * c, axis=1)
        T = float(e.mean())
        # exp(-i k.r) = exp(-i kx x) exp(-i ky y): two small tables and a matrix product.
        ix = np.arange(self.i.min(), self.i.max() + 1)
        jy = np.arange(0, self.j.max() + 1)
        weights = np.column_stack((np.ones(N), e - T, c[:, 0], c[:, 1]))
        # The tables take N (5 n_ix + n_jy) complex numbers: summed over blocks of
        # MODE_BLOCK particles, a sample's memory stays bounded at any N (one block,
        # and so the same bits, up to MODE_BLOCK).
        grids: np.ndarray | None = None
        for start in range(0, N, MODE_BLOCK):
            block = slice(start, min(N, start + MODE_BLOCK))
            x, y = r[block, 0], r[block, 1]
            ex = _phase_table(np.exp(-2j * np.pi * x / self.lx), int(ix[0]), int(ix[-1]))
            ey = _phase_table(np.exp(-2j * np.pi * y / self.ly), 0, int(jy[-1]))
            # sum_n w_n ex_ni ey_nj for the four weights at once, as one complex matrix product
            left = (weights[block, :, None] * ex[:, None, :]).reshape(x.size, -1)
            product = (left.T @ ey).reshape(weights.shape[1], -1)
            if grids is None:
                grids = product
            else:
                grids += product
            del ex, ey, left, product  # before the next block's tables are built
        assert grids is not None  # N >= 1
        grids = grids.reshape(weights.shape[1], ix.size, jy.size)
        sel = grids[:, self.i - ix[0], self.j]
        dn, de, vx, vy = sel
        khat = self.k_vectors / self.k[:, None]
        return {
            "n": dn,
            "T": de / n,
            "l": (khat[:, 0] * vx + khat[:, 1] * vy) / n,
            "t": (-khat[:, 1] * vx + khat[:, 0] * vy) / n,
        }

    def _modes_3d(self, r: np.ndarray, v: np.ndarray) -> dict[str, np.ndarray]:
        """:meth:`modes` of a 3D sample: exp(-i k.r) = e_x e_y e_z, one product per l."""
        N = r.shape[0]
        n = N / self.volume
        c = v - v.mean(axis=0)
        e = self.m * np.sum(c * c, axis=1) / 3.0  # T_j
        T = float(e.mean())
        ix = np.arange(self.i.min(), self.i.max() + 1)
        jy = np.arange(self.j.min(), self.j.max() + 1)
        lz = np.arange(0, self.l.max() + 1)
        weights = np.column_stack((np.ones(N), e - T, c))  # (N, 5)
        grids = np.zeros((weights.shape[1], ix.size, jy.size, lz.size), dtype=complex)
        assert self.lz is not None
        for start in range(0, N, MODE_BLOCK):
            block = slice(start, min(N, start + MODE_BLOCK))
            x, y, z = r[block, 0], r[block, 1], r[block, 2]
            ex = _phase_table(np.exp(-2j * np.pi * x / self.lx), int(ix[0]), int(ix[-1]))
            ey = _phase_table(np.exp(-2j * np.pi * y / self.ly), int(jy[0]), int(jy[-1]))
            ez = _phase_table(np.exp(-2j * np.pi * z / self.lz), 0, int(lz[-1]))
            wx = weights[block, :, None] * ex[:, None, :]  # (n, 5, nx)
            for col in range(lz.size):
                left = (wx * ez[:, col, None, None]).reshape(x.size, -1)
                grids[:, :, :, col] += (left.T @ ey).reshape(weights.shape[1], ix.size, jy.size)
            del ex, ey, ez, wx
        sel = grids[:, self.i - ix[0], self.j - jy[0], self.l]
        dn, de, vx, vy, vz = sel
        khat = self.k_vectors / self.k[:, None]
        e1, e2 = transverse_basis(khat)
        velocity = np.stack((vx, vy, vz), axis=1)  # (k, 3)
        return {
            "n": dn,
            "T": de / n,
            "l": np.sum(khat * velocity, axis=1) / n,
            "t": np.sum(e1 * velocity, axis=1) / n,
            "u": np.sum(e2 * velocity, axis=1) / n,
        }

    def _shell_correlations(self, f: dict[str, np.ndarray]) -> np.ndarray:
        """(a b*) / V for the five pairs of :data:`FIELDS`, averaged over each shell.

        In 3D S_tt is the mean of the two transverse components' (t and u).
        """
        V = self.volume
        transverse = np.abs(f["t"]) ** 2
        if self.dimensions == 3:
            transverse = 0.5 * (transverse + np.abs(f["u"]) ** 2)
        products = (
            np.stack(
                (
                    np.abs(f["n"]) ** 2,
                    np.real(f["n"] * np.conj(f["T"])),
                    np.abs(f["T"]) ** 2,
                    np.abs(f["l"]) ** 2,
                    transverse,
                )
            )
            / V
        )
        return np.stack(
            [np.bincount(self._shell_index, weights=row) / self._count for row in products]
        )

    def add(self, positions: ArrayLike, velocities: ArrayLike) -> StructureFactorAccumulator:
        """Add one configuration (positions [R], velocities); returns self."""
        f = self.modes(positions, velocities)
        # The samples keep only shell means (for the errors), the modes their sums.
        self._samples.append(self._shell_correlations(f))
        for name in self._mode_sums:
            self._mode_sums[name] += f[name]
        return self

    def _static_part(self) -> np.ndarray:
        """|<delta a(k)>|^2 / V per field and shell: the time-independent modulation.

        Fixed intruders exclude the gas from parts of the box, so <delta n(k)>
        is not zero (the holes' form factor); the theory's S(k) is that of the
        homogeneous gas, the connected correlation <|delta a|^2> - |<delta a>|^2.
        """
        count = max(self.n_samples, 1)
        return self._shell_correlations(
            {name: value / count for name, value in self._mode_sums.items()}
        )

    @property
    def n_samples(self) -> int:
        """Number of configurations added."""
        return len(self._samples)

    def state(self) -> dict[str, np.ndarray]:
        """What the samples added so far leave, as arrays (a checkpoint's part).

        ``samples``: (samples, fields, shells) shell means of :data:`FIELDS`;
        ``mode_sums``: (4, wave vectors) complex sums of the modes n, T, l, t
        (5 in 3D: n, T, l, t, u).  The wave vectors follow from the
        constructor's arguments.
        """
        return {
            "samples": np.array(self._samples, dtype=float).reshape(
                len(self._samples), len(FIELDS), self.shells.size
            ),
            "mode_sums": np.stack([self._mode_sums[name] for name in self._names]),
        }

    def from_state(self, state: dict[str, np.ndarray]) -> StructureFactorAccumulator:
        """Continue from :meth:`state` of an accumulator built the same way; returns self."""
        samples = np.asarray(state["samples"], dtype=float)
        sums = np.asarray(state["mode_sums"])
        if samples.ndim != 3 or samples.shape[1:] != (len(FIELDS), self.shells.size):
            expected = f"(n, {len(FIELDS)}, {self.shells.size})"
            raise ValueError(f"samples has shape {samples.shape}, expected {expected}")
        rows = len(self._names)
        if sums.shape != (rows, self.k.size) or not np.iscomplexobj(sums):
            expected = f"complex ({rows}, {self.k.size})"
            raise ValueError(f"mode_sums has shape {sums.shape}, expected {expected}")
        self._samples = list(samples)
        self._mode_sums = {name: sums[i].copy() for i, name in enumerate(self._names)}
        return self

    def to_dataset(self) -> xr.Dataset:
        """Shell-averaged S_ab(k) with standard errors from block averaging over samples."""
        if not self._samples:
            raise ValueError("no samples added")
        data = np.stack(self._samples)  # (sample, field, shell)
        static = self._static_part()
        mean = data.mean(axis=0) - static
        error = np.full_like(mean, np.nan)
        if data.shape[0] >= 2:
            for f in range(mean.shape[0]):
                for s in range(mean.shape[1]):
                    error[f, s] = block_average(data[:, f, s], min_blocks=4).error
        k_shell = np.bincount(self._shell_index, weights=self.k) / self._count
        units = {"nn": "1/R^2", "nT": "E", "TT": "E^2 R^2", "ll": "E R^2/m", "tt": "E R^2/m"}
        if self.dimensions == 3:
            units = {name: unit.replace("R^2", "R^3") for name, unit in units.items()}
        variables = {}
        for f, name in enumerate(FIELDS):
            variables[f"S_{name}"] = (
                "k",
                mean[f],
                {"units": units[name], "long_name": f"connected S_{name}"},
            )
            variables[f"S_{name}_err"] = (
                "k",
                error[f],
                {"units": units[name], "long_name": f"standard error of S_{name}"},
            )
            variables[f"S_{name}_static"] = (
                "k",
                static[f],
                {"units": units[name], "long_name": f"|<delta a>|^2/V subtracted from S_{name}"},
            )
        return xr.Dataset(
            variables,
            coords={
                "k": ("k", k_shell, {"units": "1/R", "long_name": "mean |k| of the shell"}),
                "n_modes": (
                    "k",
                    self._count,
                    {"units": "1", "long_name": "wave vectors in the shell"},
                ),
            },
            attrs={
                "n_samples": self.n_samples,
                "box_lx": self.lx,
                "box_ly": self.ly,
                **({} if self.lz is None else {"box_lz": self.lz}),
            },
        )

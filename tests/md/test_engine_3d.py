"""The engine in three dimensions: hard spheres against a plain event loop, conservation, bits."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from drivengas.geometry import Box, Sphere
from drivengas.md import Simulation, State
from drivengas.md._kernels import engine as engine_2d
from drivengas.md._kernels import for_dimensions
from drivengas.md._kernels import layout as k2
from tests.md import naive_3d

K3 = for_dimensions(3).layout


def cube_for(n, eta):
    """A cube holding n spheres of radius 1 at volume fraction eta [R]."""
    return Box.cube((n * 4.0 / 3.0 * math.pi / eta) ** (1.0 / 3.0))


def overlapping_pairs(r, sides, sigma=2.0, tol=1e-9):
    """Pairs closer than sigma - tol, all N (N - 1) / 2 of them checked (minimum image)."""
    L = np.asarray(sides)
    i, j = np.triu_indices(len(r), k=1)
    d = r[j] - r[i]
    d -= L * np.round(d / L)
    return int(np.sum(np.einsum("ij,ij->i", d, d) < (sigma - tol) ** 2))


def test_the_3d_kernels_are_their_own_modules_with_3d_rows():
    three = for_dimensions(3)
    assert three.engine.run_events is not engine_2d.run_events
    assert three.DIMENSIONS == 3 and K3.DIMENSIONS == 3 and k2.DIMENSIONS == 2
    assert three.engine.__file__ == engine_2d.__file__  # one source, not a copy
    assert (K3.PF_COLS, K3.PINT_COLS) == (10, 16)  # 80-byte and 64-byte rows
    sim = Simulation(cube_for(200, 0.2), 200, seed=1)
    assert sim.state.dimensions == 3 and sim.state.pf.shape == (200, K3.PF_COLS)
    assert sim.positions().shape == (200, 3) and sim.velocities().shape == (200, 3)
    assert sim.state.pf.ctypes.data % 64 == 0 and sim.state.pint.ctypes.data % 64 == 0


def test_the_3d_layout_names_every_column_once_within_its_size():
    for array, (names, size_name) in K3.INDEX_GROUPS.items():
        values = [getattr(K3, name) for name in names]
        size = getattr(K3, size_name)
        assert len(set(values)) == len(values), array
        assert all(isinstance(v, int) and 0 <= v < size for v in values), array
        if array != "pint":  # pint's last three columns pad its rows to 64 bytes
            assert sorted(values) == list(range(size)), array
    # the columns that the queues and the status codes share keep their 2D indices
    for name in ("ALPHA", "DT", "C_PP", "A_VIRIAL", "LX", "LY", "RAD", "SIG2", "IA", "IKIND"):
        assert getattr(K3, name) == getattr(k2, name), name
    assert k2.Z is None and k2.VZ is None and k2.CZ is None and k2.LZ is None


def test_elastic_spheres_conserve_energy_and_momentum_and_never_overlap():
    sim = Simulation(cube_for(500, 0.3), 500, temperature=1.3, seed=11)
    e0, p0 = sim.state.kinetic_energy(), sim.state.momentum()
    assert np.allclose(p0, 0, atol=1e-12) and p0.shape == (3,)
    assert sim.temperature_with_drift() == pytest.approx(1.3, rel=1e-12)  # (3/2) N T
    total = 0
    for _ in range(8):
        r = sim.run(collisions=25_000)
        total += r.collisions
        assert overlapping_pairs(sim.positions(), sim.state.box) == 0
    assert total == 200_000
    assert sim.state.kinetic_energy() == pytest.approx(e0, rel=1e-12)
    np.testing.assert_allclose(sim.state.momentum(), p0, atol=1e-10)
    c = sim.state.counters
    assert c[K3.C_EVENTS] == c[K3.C_PP] + c[K3.C_CROSS] + c[K3.C_INVALID] + c[K3.C_NULL]


def _naive_case(kind):
    n, eta = 30, 0.15
    box = cube_for(n, eta)
    spheres = [Sphere(0.5 * box.lx, 0.5 * box.ly, 0.5 * box.lz, 1.5)] if kind == "intruder" else []
    kw = dict(alpha=0.8, alpha_wall=0.7) if kind != "elastic" else {}
    if kind == "driven":
        kw.update(noise=0.5, dt=0.3)
    sim = Simulation(box, n, intruders=spheres, seed=21, elastic_threshold=0.0, **kw)
    table = [(s.x, s.y, s.z, s.radius) for s in spheres]
    return sim, box, table, kw


@pytest.mark.parametrize("kind", ["elastic", "inelastic", "intruder", "driven"])
def test_every_event_is_the_next_event_of_a_plain_loop(kind):
    # The engine (cells of 27, one pending event per particle, lazy
    # invalidation, delayed states, the calendar, the rebuild at every bath
    # step) against naive_3d: from the engine's state, the plain loop finds
    # the earliest event over all pairs and images, applies it, and the
    # engine, run to just after that time, must have done that event alone,
    # with the same velocities and the same positions.
    sim, box, table, kw = _naive_case(kind)
    alpha, alpha_w = kw.get("alpha", 1.0), kw.get("alpha_wall", kw.get("alpha", 1.0))
    sim.run(collisions=300)  # leave the initial state
    checked = {"pair": 0, "wall": 0}
    for _ in range(300):
        r0, v0 = sim.positions(), sim.velocities()
        event = naive_3d.next_event(r0, v0, box.sides, table)
        r1, v1, out = naive_3d.apply(event, r0, v0, box.sides, table, alpha, alpha_w)
        gap = naive_3d.next_event(r1, v1, box.sides, table).dt
        delta = min(1e-7, 0.5 * gap)
        c0 = sim.state.counters.copy()
        imp0 = sim.state.impulse.copy()
        sim.run(time=event.dt + delta)
        c1 = sim.state.counters
        if c1[K3.C_STEP_INDEX] != c0[K3.C_STEP_INDEX]:
            continue  # a bath step: the kicks changed every velocity
        pairs, walls = c1[K3.C_PP] - c0[K3.C_PP], c1[K3.C_WALL] - c0[K3.C_WALL]
        assert (pairs, walls) == ((1, 0) if event.kind == "pair" else (0, 1))
        v = sim.velocities()
        changed = set(np.flatnonzero(np.any(v != v0, axis=1)))
        assert changed == ({event.i, event.j} if event.kind == "pair" else {event.i})
        np.testing.assert_allclose(v, v1, rtol=0, atol=1e-12)
        # positions a time delta after the event: the event's time to round-off
        expected = np.mod(r1 + v1 * delta, box.sides)
        d = sim.positions() - expected
        d -= np.asarray(box.sides) * np.round(d / np.asarray(box.sides))
        assert np.max(np.abs(d)) < 1e-10
        if event.kind == "wall":
            np.testing.assert_allclose(sim.state.impulse - imp0, [out], rtol=0, atol=1e-12)
        checked[event.kind] += 1
    assert checked["pair"] > (100 if kind == "driven" else 150)
    if kind == "intruder":
        assert checked["wall"] > 5


@pytest.mark.parametrize("alpha", [1.0, 0.7])
def test_driven_spheres_balance_energy_to_round_off_and_inject_3_gamma(alpha):
    noise = 0.7
    sim = Simulation(
        cube_for(400, 0.25), 400, alpha=alpha, alpha_wall=0.9, noise=noise, dt=0.1, seed=3,
        intruders=[Sphere(5.0, 6.0, 7.0, 2.5)],
    )  # fmt: skip
    r = sim.run(time=300.5 * sim.dt)  # half a step past the 300th kick: no round-off tie
    assert r.bath_steps == 300 and r.wall_collisions > 30
    assert abs(r.energy_balance) < 1e-11 * (r.energy_injected + r.energy_start)
    # <Delta E> per kick = m <|k|^2> / 2 = 3 Gamma dt per sphere (v . k averages out)
    assert r.energy_injected / (r.duration * sim.n_particles) == pytest.approx(3 * noise, rel=0.05)
    if alpha < 1:
        assert r.energy_lost_pp == pytest.approx((1 - alpha**2) * r.approach_energy, rel=1e-3)
    sim.check_no_overlap()


def test_mean_kick_removal_conserves_the_momentum_of_spheres():
    sim = Simulation(cube_for(300, 0.2), 300, alpha=0.8, noise=1.0, dt=0.1, seed=4,
                     remove_mean_kick=True)  # fmt: skip
    sim.run(collisions=20_000)
    assert sim.state.counters[K3.C_STEPS] > 10
    np.testing.assert_allclose(sim.state.momentum(), 0, atol=1e-10)


def test_sphere_intruders_take_the_gas_momentum_and_no_torque():
    bodies = [Sphere(4.0, 8.0, 1.0, 3.0), Sphere(12.0, 8.0, 9.0, 2.0)]  # the first across z = 0
    sim = Simulation(Box(16.0, 17.0, 18.0), phi_gas=0.25, alpha=0.9, alpha_wall=0.8,
                     intruders=bodies, seed=8)  # fmt: skip
    p0 = sim.state.momentum()
    for _ in range(4):
        sim.run(collisions=10_000)
        sim.check_no_overlap()
    assert sim.state.impulse.shape == (2, 3) and sim.state.angular_impulse.shape == (2, 3)
    np.testing.assert_allclose(sim.state.momentum() - p0, -sim.state.impulse.sum(axis=0), atol=1e-9)
    assert sim.state.counters[K3.C_WALL] > 500 and np.all(np.abs(sim.state.impulse) > 0)
    # every impulse is along a radius of the smooth sphere: no moment about its centre
    scale = np.abs(sim.state.impulse).max() * 4.0
    assert np.max(np.abs(sim.state.angular_impulse)) < 1e-9 * scale


def klm(eta):
    """Kolafa, Labik & Malijevsky's Z of hard spheres (Phys. Chem. Chem. Phys. 6, 2335, 2004).

    (1 + eta + eta^2 - 2/3 (eta^3 + eta^4)) / (1 - eta)^3, the
    Carnahan-Starling form with its correction; within 1e-4 of the virial
    series to B10 at eta = 0.3 (written with eta^3 (1 + eta^2) instead it
    is 0.3 % above that series, 0.7 % at 0.4).
    """
    return (1 + eta + eta**2 - 2.0 / 3.0 * (eta**3 + eta**4)) / (1 - eta) ** 3


def test_klm_is_the_packages_reference_and_the_virial_series():
    from drivengas.theory import hard_spheres

    for eta in (0.2, 0.3, 0.4, 0.45, 0.49):
        assert float(hard_spheres.compressibility_factor_klm(eta)) == pytest.approx(
            klm(eta), rel=1e-3
        )
    z, err = hard_spheres.virial_compressibility_factor(0.3)
    assert klm(0.3) == pytest.approx(float(z), abs=float(err) + 1e-3)


def test_elastic_pressure_is_kolafa_labik_malijevsky_and_the_collision_rate_follows_z():
    # Z of hard spheres at eta = 0.3 against KLM (3.9843; the finite-N shift
    # at N = 500 is below the bound), and two identities of an equilibrium
    # gas: the virial per collision is m sigma <|v_n|> = sigma sqrt(pi m T),
    # so omega sigma sqrt(m/T) = 6 (Z - 1) / sqrt(pi), and the colliding
    # pairs' mean m v_n^2 / 4 is T (molecular chaos)
    eta = 0.3
    sim = Simulation(cube_for(500, eta), 500, seed=21)
    sim.run(collisions=50_000)  # forget the initial state
    T = sim.temperature_with_drift()
    zs, rates, approach = [], [], []
    for _ in range(10):
        r = sim.run(collisions=50_000)
        z = r.compressibility_factor(T)
        zs.append(z)
        identity = 6 * (z - 1) / math.sqrt(math.pi)  # omega sigma sqrt(m/T)
        rates.append(r.collision_frequency * 2.0 / math.sqrt(T) / identity)
        approach.append(r.collision_temperature / T)
    z, dz = np.mean(zs), np.std(zs, ddof=1) / math.sqrt(len(zs))
    assert abs(z - klm(eta)) < 3 * dz + 0.003 * klm(eta), (z, dz, klm(eta))
    assert dz < 0.005 * z
    assert np.mean(rates) == pytest.approx(1.0, abs=0.01)
    assert np.mean(approach) == pytest.approx(1.0, abs=0.01)


def test_a_3d_state_round_trip_continues_bit_for_bit():
    def make():
        return Simulation(cube_for(300, 0.25), 300, alpha=0.8, noise=0.5, dt=0.2, seed=2,
                          intruders=[Sphere(7.0, 7.0, 7.0, 2.0)])  # fmt: skip

    sim = make()
    sim.run(collisions=10_000)
    saved = sim.state.to_arrays()
    sim.run(collisions=10_000)
    resumed = Simulation.from_state(State.from_arrays(saved))
    assert resumed.state.dimensions == 3
    resumed.run(collisions=10_000)
    names = ("pf", "pint", "accum", "impulse", "angular_impulse", "counters", "qhead", "clock")
    for name in names:
        np.testing.assert_array_equal(getattr(sim.state, name), getattr(resumed.state, name))
    assert sim.state.rng.bit_generator.state == resumed.state.rng.bit_generator.state
    # and cut into calls, or run by time to the same instant: the same bits
    a, b = make(), make()
    a.run(collisions=12_000)
    for _ in range(4):
        b.run(collisions=3_000)
    np.testing.assert_array_equal(a.state.pf, b.state.pf)
    np.testing.assert_array_equal(a.state.accum, b.state.accum)


@pytest.mark.parametrize("driven", [False, True])
def test_the_queues_the_sort_and_the_look_ahead_agree_in_3d(driven):
    kw = dict(alpha=0.8, noise=1.0, dt=0.2) if driven else {}
    bodies = [Sphere(6.0, 6.0, 6.0, 2.0)]
    runs = {}
    for name, extra in (("plain", {}), ("sorted", dict(sort_particles=True)),
                        ("hinted", {}), ("heap", dict(queue="heap"))):  # fmt: skip
        sim = Simulation(cube_for(400, 0.25), 400, seed=18, intruders=bodies, **kw, **extra)
        if name == "hinted":
            assert sim.state.la[K3.LA_ON] == 0
            sim.state.la[K3.LA_ON] = 1  # the cursor only hints the caches: the same bits
        sim.run(collisions=150 if name in ("sorted", "heap") else 20_000)
        runs[name] = sim
    plain, hinted = runs["plain"], runs["hinted"]
    assert plain.time == hinted.time
    for name in ("pf", "pint", "qhead", "qmeta", "cell_head", "impulse", "counters"):
        np.testing.assert_array_equal(getattr(plain.state, name), getattr(hinted.state, name))
    if driven:  # kicks are drawn in row order: a renumbered run is another trajectory
        r = runs["sorted"].run(collisions=20_000)
        assert runs["sorted"].state.counters[K3.C_SORTS] > 0
        assert abs(r.energy_balance) < 1e-11 * (r.energy_injected + r.energy_start)
        assert sorted(runs["sorted"].state.pid) == list(range(400))
        return
    # the sort renumbers rows, the heap breaks ties differently: the same events
    # until chaos amplifies round-off (a few collisions per particle)
    short = Simulation(cube_for(400, 0.25), 400, seed=18, intruders=bodies, **kw)
    short.run(collisions=150)
    for name in ("sorted", "heap"):
        other = runs[name]
        assert other.time == pytest.approx(short.time, rel=1e-9)
        np.testing.assert_allclose(other.positions(), short.positions(), atol=1e-7)


def test_a_start_near_freezing_is_a_fluid_without_overlaps():
    # eta = 0.49 is beyond random insertion (jammed at 0.38), and a lattice
    # would not melt there (the crystal is metastable): smaller spheres
    # inserted at random, grown to R with their overlaps removed, then
    # melted; its pressure is the fluid's (KLM 12.17; a crystal's is ~9.5)
    sim = Simulation(cube_for(500, 0.49), 500, seed=4, temperature=2.0)
    assert sim.phi_gas == pytest.approx(0.49, abs=4.2 / sim.box.volume)
    assert overlapping_pairs(sim.positions(), sim.state.box) == 0
    assert sim.temperature_with_drift() == pytest.approx(2.0)
    np.testing.assert_allclose(sim.state.momentum(), 0, atol=1e-10)
    zs = [sim.run(collisions=10_000).compressibility_factor(2.0) for _ in range(10)]
    assert np.mean(zs) == pytest.approx(klm(0.49), rel=0.01)
    assert overlapping_pairs(sim.positions(), sim.state.box) == 0


def test_bad_3d_input_is_refused_with_its_reason():
    with pytest.raises(ValueError, match="0.49"):
        Simulation(Box.cube(20.0), phi_gas=0.5)
    with pytest.raises(ValueError, match="too small"):
        Simulation(Box(20.0, 20.0, 5.0), 10)
    with pytest.raises(ValueError, match="sphere"):
        from drivengas.geometry import Disk

        Simulation(Box.cube(20.0), 10, intruders=[Disk(5.0, 5.0, 2.0)])
    with pytest.raises(ValueError, match=r"shape \(10, 3\)"):
        Simulation(Box.cube(20.0), 10, positions=np.zeros((10, 2)))


_TWINS = """
import json, numpy as np
from drivengas.md._kernels import for_dimensions
# the same kernel of both packages, of the same argument types: a sphere
# intruder at the origin, clearance 1: points (M, D) at distance 1.5 in x, 3 and 0.5 in z
intr2 = np.array([[0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0]])
intr3 = np.array([[0.0, 0.0, 0.0, 1.0, 1.0, 1.0, 0.0, 0.0]])
p2 = np.array([[1.5, 0.0]])
p3 = np.array([[0.0, 0.0, 3.0]])  # clear in 3D; its (x, y) would not be clear in 2D
two = for_dimensions(2).initial.clear_of_intruders
three = for_dimensions(3).initial.clear_of_intruders
out = [bool(two(p2, intr2, 50.0, 50.0, 1.0)[0]), bool(three(p3, intr3, 50.0, 50.0, 1.0, 50.0)[0])]
out += [bool(three(np.array([[0.0, 0.0, 0.5]]), intr3, 50.0, 50.0, 1.0, 50.0)[0])]
print(json.dumps(out + [f.stats.cache_hits.total() for f in (two, three)]))
"""


def test_numbas_cache_keeps_the_2d_and_3d_kernels_apart(tmp_path):
    # numba names a cache entry by source file, function and argument types,
    # which the two packages share: without the 3D tag, a second process would
    # load one package's machine code for the other's kernel
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))

    def run():
        proc = subprocess.run([sys.executable, "-c", _TWINS], env=env, capture_output=True,
                              text=True)  # fmt: skip
        assert proc.returncode == 0, proc.stderr
        return json.loads(proc.stdout)

    assert run() == [False, True, False, 0, 0]  # compiled: 2D at 1.5 R is inside R_I + 1
    assert run() == [False, True, False, 1, 1]  # loaded, each its own
    names = [p.name for p in tmp_path.rglob("*.nbi")]
    assert any(".3d." in n for n in names) and any(".3d." not in n for n in names)

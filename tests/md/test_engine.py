"""Event loop: conservation, no overlaps, reproducibility, pressure, driven state."""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

from drivengas.geometry import Disk, Ellipse
from drivengas.md import InelasticCollapseError, Simulation, State
from drivengas.md._kernels import engine, hints
from drivengas.md._kernels import layout as k
from drivengas.theory import enskog
from tests.md import naive


def test_elastic_undriven_conserves_energy_momentum_and_never_overlaps():
    sim = Simulation(40.0, phi=0.35, temperature=1.3, seed=11)
    e0, p0 = sim.state.kinetic_energy(), sim.state.momentum()
    assert np.allclose(p0, 0, atol=1e-12)
    total = 0
    for _ in range(10):
        r = sim.run(collisions=100_000)
        total += r.collisions
        sim.check_no_overlap()
    assert total == 1_000_000
    assert sim.state.kinetic_energy() == pytest.approx(e0, rel=1e-12)
    np.testing.assert_allclose(sim.state.momentum(), p0, atol=1e-10)
    c = sim.state.counters
    assert c[k.C_PP] == total and c[k.C_WALL] == 0 and c[k.C_ELLIPSE] == 0
    assert c[k.C_EVENTS] == c[k.C_PP] + c[k.C_CROSS] + c[k.C_INVALID] + c[k.C_NULL]
    assert sim.temperature_with_drift() == pytest.approx(1.3, rel=1e-12)


def test_same_seed_same_bits_and_chunking_is_invisible():
    def make():
        return Simulation(30.0, phi=0.3, alpha=0.8, noise=0.5, dt=0.2, seed=5)

    a, b, c = make(), make(), make()
    np.testing.assert_array_equal(a.positions(), b.positions())
    a.run(collisions=30_000)
    for _ in range(6):
        b.run(collisions=5_000)
    c.run(time=a.time)  # by time, up to the same instant
    c.run(collisions=30_000 - c.state.counters[k.C_PP])
    for other in (b, c):
        np.testing.assert_array_equal(a.state.pf, other.state.pf)
        np.testing.assert_array_equal(a.state.accum, other.state.accum)
    assert a.state.rng.bit_generator.state == b.state.rng.bit_generator.state
    d = Simulation(30.0, phi=0.3, alpha=0.8, noise=0.5, dt=0.2, seed=6)
    assert not np.array_equal(a.positions(), d.positions())


def test_compile_changes_nothing_and_types_the_arguments_as_run_does():
    sim = Simulation(30.0, phi=0.3, alpha=0.8, noise=0.5, dt=0.2, seed=5)
    before = sim.state.to_arrays()
    assert sim.compile() >= 0.0
    after = sim.state.to_arrays()
    assert after.pop("rng_state") == before.pop("rng_state")
    for name, array in before.items():
        np.testing.assert_array_equal(after[name], array, err_msg=name)
    compiled = len(engine.run_events.signatures)
    sim.run(collisions=1_000)
    assert len(engine.run_events.signatures) == compiled  # run found what compile made


def test_state_round_trip_continues_bit_for_bit():
    sim = Simulation(
        30.0,
        phi=0.3,
        alpha=0.8,
        noise=0.5,
        dt=0.2,
        seed=2,
        intruders=[Disk(15.0, 15.0, 4.0)],
    )
    sim.run(collisions=10_000)
    saved = sim.state.to_arrays()
    sim.run(collisions=10_000)
    resumed = Simulation.from_state(State.from_arrays(saved))
    resumed.run(collisions=10_000)
    for name in ("pf", "pint", "accum", "impulse", "counters", "heap"):
        np.testing.assert_array_equal(getattr(sim.state, name), getattr(resumed.state, name))


def test_state_refuses_rows_the_kernels_would_misread():
    # the kernels address the rows with compile-time widths, unchecked
    saved = Simulation(30.0, phi=0.3, seed=2).state.to_arrays()
    for name, bad in (
        ("pf", saved["pf"][:, :-1]),
        ("pint", np.zeros((saved["pint"].shape[0] + 1, k.PINT_COLS), dtype=np.int32)),
        ("pf", np.asfortranarray(saved["pf"])),
    ):
        with pytest.raises(ValueError, match=name):
            State.from_arrays({**saved, name: bad})


def test_state_rows_start_on_cache_lines_with_their_values_kept():
    # numpy gives 16-byte alignment; the state copies the rows onto 64-byte
    # lines (md/state.py), whatever the arrays it is given
    from drivengas.md.state import ARRAY_FIELDS, CACHE_LINE

    saved = Simulation(30.0, phi=0.3, seed=2).state.to_arrays()
    for offset in (0, 16, 48):  # bytes past a line: every kind of misalignment
        arrays = dict(saved)
        for name in ("pf", "pint"):
            rows = saved[name]
            buf = np.empty(rows.nbytes + 2 * CACHE_LINE, dtype=np.uint8)
            start = (-buf.ctypes.data) % CACHE_LINE + offset
            moved = buf[start : start + rows.nbytes].view(rows.dtype).reshape(rows.shape)
            moved[...] = rows
            assert moved.ctypes.data % CACHE_LINE == offset
            arrays[name] = moved
        state = State(**{n: arrays[n] for n in ARRAY_FIELDS}, rng=np.random.default_rng(0))
        for name in ("pf", "pint"):
            assert getattr(state, name).ctypes.data % CACHE_LINE == 0
            assert getattr(state, name).flags.c_contiguous
            np.testing.assert_array_equal(getattr(state, name), saved[name])


def test_time_target_stops_exactly():
    sim = Simulation(30.0, phi=0.2, seed=1)
    sim.run(time=1.2345)
    assert sim.time == pytest.approx(1.2345, abs=1e-12)
    sim.check_no_overlap()


@pytest.mark.parametrize("alpha", [1.0, 0.7])
def test_driven_energy_balance_to_round_off(alpha):
    sim = Simulation(
        30.0,
        phi=0.3,
        alpha=alpha,
        noise=1.0,
        dt=0.1,
        seed=3,
        intruders=[Disk(10.0, 10.0, 3.0), Ellipse(22.0, 20.0, 5.0, 2.0, 0.4)],
        alpha_wall=0.9,
    )
    r = sim.run(collisions=50_000)
    assert (
        r.bath_steps > 10 and r.wall_collisions > 100 and r.kicks == r.bath_steps * sim.n_particles
    )
    scale = r.energy_injected + r.energy_start
    assert abs(r.energy_balance) < 1e-11 * scale
    if alpha < 1:
        assert r.energy_lost_pp > 0 and r.energy_lost_wall > 0
    # each collision loses (1 - alpha^2) m v_n^2 / 4, except below the elastic
    # threshold (nothing), so the approach sum bounds the loss, nearly tightly
    assert r.approach_energy > 0
    assert r.energy_lost_pp <= (1 - alpha**2) * r.approach_energy * (1 + 1e-12)
    assert r.energy_lost_pp == pytest.approx((1 - alpha**2) * r.approach_energy, rel=1e-3)
    sim.check_no_overlap()


def test_mean_kick_removal_conserves_momentum_without_intruders():
    sim = Simulation(30.0, phi=0.3, alpha=0.8, noise=1.0, dt=0.1, seed=4, remove_mean_kick=True)
    sim.run(collisions=20_000)
    np.testing.assert_allclose(sim.state.momentum(), 0, atol=1e-10)


@pytest.mark.parametrize("shape", ["disk", "ellipse"])
def test_intruder_impulse_balances_gas_momentum(shape):
    body = Disk(20.0, 20.0, 6.0) if shape == "disk" else Ellipse(20.0, 20.0, 8.0, 2.5, 0.7)
    sim = Simulation(
        40.0,
        phi=0.3,
        alpha=0.9,
        alpha_wall=0.8,
        seed=8,
        intruders=[body],
        temperature=1.0,
    )
    p0 = sim.state.momentum()
    for _ in range(4):
        sim.run(collisions=10_000)
        sim.check_no_overlap()
    # undriven: the gas's momentum change is minus the impulse given to the intruder
    np.testing.assert_allclose(sim.state.momentum() - p0, -sim.state.impulse.sum(axis=0), atol=1e-9)
    assert sim.state.counters[k.C_WALL] > 200
    assert sim.state.counters[k.C_ELLIPSE] == 0


def test_intruders_in_cells_not_scanned_everywhere():
    sim = Simulation(40.0, phi=0.1, seed=1, intruders=[Disk(10.0, 10.0, 3.0)])
    s = sim.state
    listed = np.diff(s.cstart)
    assert 0 < listed.sum() < 0.1 * len(listed)


def test_pressure_and_collision_frequency_identity_phi_03():
    phi = 0.3
    sim = Simulation(60.0, phi=phi, seed=21)
    sim.run(collisions=100_000)  # forget the RSA start
    T = sim.temperature_with_drift()
    zs, ws, approach = [], [], []
    for _ in range(8):
        r = sim.run(collisions=100_000)
        z = r.compressibility_factor(T)
        zs.append(z)
        ws.append(
            r.collision_frequency * 2.0 * math.sqrt(1.0 / T) / (4 * (z - 1) / math.sqrt(math.pi))
        )
        approach.append(r.collision_temperature / T)
    z, dz = np.mean(zs), np.std(zs, ddof=1) / math.sqrt(len(zs))
    henderson = float(enskog.compressibility_factor(phi))
    assert abs(z / henderson - 1) < 0.02, (z, dz, henderson)
    assert dz < 0.005 * z
    # omega sigma sqrt(m/T) = 4 (Z - 1) / sqrt(pi), both measured
    assert np.mean(ws) == pytest.approx(1.0, abs=0.01)
    # molecular chaos holds exactly in equilibrium: the colliding pairs' mean
    # m v_n^2 / 4 is T (measured: 1 - 0.0011 +- 0.0005 here, 1 - 0.0007 +-
    # 0.0008 at N = 4000); its statistical error is ~1e-3
    assert np.mean(approach) == pytest.approx(1.0, abs=0.005)


def test_driven_steady_temperature_near_t_mf():
    phi, alpha, noise = 0.24, 0.8, 1.0
    sim = Simulation(50.0, phi=phi, alpha=alpha, noise=noise, dt=0.05, seed=9, temperature=1.0)
    t_mf = float(enskog.t_mf(sim.phi_gas, alpha, noise))
    n = sim.n_particles
    sim.run(collisions=60 * n)  # relax from T0 towards T_s
    temps = []
    balance = []
    for _ in range(40):
        r = sim.run(collisions=5 * n)
        temps.append(sim.temperature_with_drift())
        balance.append(abs(r.energy_balance) / (r.energy_injected + r.energy_start))
    ratio = np.mean(temps) / t_mf
    assert 0.98 < ratio < 1.10, ratio
    assert max(balance) < 1e-11


def test_free_cooling_follows_haffs_law():
    """An undriven inelastic gas cools as T0 / (1 + t / t0)^2 (Haff), t0 = 2 / zeta(T0).

    Started from an equilibrated elastic gas (random placement has the wrong
    contact value), so that the first collisions already have the
    equilibrium structure.  sqrt(T0 / T) - 1 must be linear in t (Haff's form
    follows from zeta ~ sqrt(T)), and its slope near 1 / t0 with Enskog's
    zeta times van Noije & Ernst's Sonine factor 1 + 3 a2 / 16.  Measured
    (16 seeds, L = 160 R, phi = 0.24, over t0 / 2): slope x t0 = 0.975 +-
    0.005 at alpha = 0.9 (Sonine-corrected Enskog: 0.995) and 0.990 +- 0.002
    at 0.98 (0.998); the collision rate (0.991 +- 0.006) and the energy lost
    per collision (0.984 +- 0.004 of (1 - alpha^2) T) are both a little below
    the molecular-chaos values, as precollisional velocity correlations in
    the cooling gas make them (Soto & Mareschal, PRE 63, 041303, 2001).  The
    bounds are physical: a wrong restitution rule or collision rate misses
    them by a factor.
    """
    alpha, slopes = 0.9, []
    for seed in range(4):
        elastic = Simulation(160.0, phi=0.24, temperature=1.0, seed=seed)
        elastic.run(collisions=20 * elastic.n_particles)
        sim = Simulation(
            160.0, elastic.n_particles, alpha=alpha, positions=elastic.positions(), seed=seed
        )
        sim.set_velocities(elastic.velocities())
        T0 = sim.temperature_with_drift()
        t0 = 2.0 / float(enskog.cooling_rate(sim.phi_gas, alpha, T0))
        times, temps = [0.0], [T0]
        for _ in range(20):
            sim.run(time=t0 / 40)
            times.append(sim.time)
            temps.append(sim.temperature_with_drift())
        t, y = np.array(times), np.sqrt(T0 / np.array(temps)) - 1.0
        slope = (t @ y) / (t @ t)
        assert np.max(np.abs(y - slope * t)) < 0.01  # Haff's form (y reaches 0.5)
        slopes.append(slope * t0)
    sonine = 1.0 + 3.0 * float(enskog.sonine_a2(alpha, "free_cooling")) / 16.0
    assert 0.95 * sonine < np.mean(slopes) < 1.005 * sonine, slopes


def test_collapse_detector_stops_instead_of_hanging():
    # alpha tiny and no elastic threshold: a free-cooling dense gas collapses
    sim = Simulation(20.0, phi=0.5, alpha=0.05, elastic_threshold=0.0, collapse_factor=20.0, seed=1)
    with pytest.raises(InelasticCollapseError, match="collapse"):
        for _ in range(50):
            sim.run(collisions=200_000)


def test_bad_input_messages():
    with pytest.raises(ValueError, match="phi"):
        Simulation(20.0, phi=0.8)
    with pytest.raises(ValueError, match="alpha"):
        Simulation(20.0, phi=0.2, alpha=1.5)
    with pytest.raises(ValueError, match="exactly one"):
        Simulation(20.0)
    with pytest.raises(ValueError, match="too small"):
        Simulation(5.0, 2)


def test_energy_injection_rate_is_2_gamma_per_particle():
    noise = 0.7
    sim = Simulation(30.0, phi=0.25, alpha=0.8, noise=noise, dt=0.1, seed=12)
    r = sim.run(time=400 * sim.dt)
    n = sim.n_particles
    assert r.bath_steps == 400
    # <Delta E> per kick = m <k^2> / 2 = 2 Gamma dt per particle (v . k averages out)
    rate = r.energy_injected / (r.duration * n)
    assert rate == pytest.approx(2 * noise, rel=0.05)


@pytest.mark.parametrize("queue", ["heap", "calendar"])
def test_both_event_queues_conserve_and_do_not_overlap(queue):
    sim = Simulation(
        30.0,
        phi=0.4,
        seed=13,
        queue=queue,
        intruders=[Ellipse(15.0, 15.0, 5.0, 2.0, 0.3)],
    )
    e0 = sim.state.kinetic_energy()
    for _ in range(5):
        sim.run(collisions=20_000)
        sim.check_no_overlap()
    assert sim.state.kinetic_energy() == pytest.approx(e0, rel=1e-12)


@pytest.mark.parametrize("driven, queue", [(False, "calendar"), (True, "calendar"), (True, "heap")])
def test_every_collision_is_the_earliest_of_all_pairs(driven, queue):
    # the event loop (cells, crossings, one candidate per particle, lazy
    # invalidation, the rebuild at each bath step, the queue) against a
    # brute-force search of all pairs, one collision at a time
    kw = dict(alpha=0.8, noise=0.5, dt=0.3) if driven else {}
    sim = Simulation(30.0, phi=0.3, seed=21, queue=queue, **kw)
    sim.run(collisions=2000)  # leave the initial state
    checked = 0
    for _ in range(400):
        r0, v0, t0 = sim.positions(), sim.velocities(), sim.time
        steps0 = sim.state.counters[k.C_STEP_INDEX]
        t_bf, i, j = naive.next_pair_collision(r0, v0, sim.state.box, 2.0)
        sim.run(collisions=1)
        if sim.state.counters[k.C_STEP_INDEX] != steps0:
            continue  # a bath step came first: the kicks changed every velocity
        changed = np.flatnonzero(np.any(sim.velocities() != v0, axis=1))
        assert list(changed) == [i, j]
        assert sim.time - t0 == pytest.approx(t_bf, rel=1e-9, abs=1e-12)
        checked += 1
    assert checked > (150 if driven else 399)


def test_heap_and_calendar_give_the_same_events():
    # same events in the same order: the trajectories agree until chaos
    # amplifies the round-off of tie-breaks (a few collisions per particle)
    a = Simulation(30.0, phi=0.3, seed=14, queue="heap")
    b = Simulation(30.0, phi=0.3, seed=14, queue="calendar")
    a.run(collisions=150)
    b.run(collisions=150)
    assert a.time == pytest.approx(b.time, rel=1e-9)
    np.testing.assert_allclose(a.positions(), b.positions(), atol=1e-7)


def test_spatial_sort_keeps_particle_identity():
    a = Simulation(30.0, phi=0.3, seed=15, sort_particles=False)
    b = Simulation(30.0, phi=0.3, seed=15, sort_particles=True)
    assert not np.array_equal(b.state.pid, np.arange(b.n_particles))  # rows renumbered
    np.testing.assert_array_equal(a.positions(), b.positions())
    np.testing.assert_array_equal(a.velocities(), b.velocities())
    a.run(collisions=150)
    b.run(collisions=150)
    np.testing.assert_allclose(a.positions(), b.positions(), atol=1e-7)


def test_spatial_sort_during_a_driven_run():
    sim = Simulation(30.0, phi=0.3, alpha=0.8, noise=1.0, dt=0.5, seed=16, sort_particles=True)
    r = sim.run(collisions=40_000)
    assert sim.state.counters[k.C_SORTS] > 2
    assert abs(r.energy_balance) < 1e-11 * (r.energy_injected + r.energy_start)
    sim.check_no_overlap()
    assert sorted(sim.state.pid) == list(range(sim.n_particles))


@pytest.mark.parametrize("driven", [False, True])
def test_the_look_ahead_changes_no_bit(driven):
    # the cursor only hints the caches, and with it on a collision links i
    # into the calendar after j's prediction: switched on at small N (where
    # it is off by default) the run must give the same bits, intruders, the
    # calendar's lists and all
    bodies = [Disk(12.0, 20.0, 3.0), Ellipse(30.0, 20.0, 5.0, 2.0, 0.6)]
    kw = dict(alpha=0.8, noise=1.0, dt=0.2) if driven else {}
    runs = []
    for on in (0, 1):
        sim = Simulation(45.0, phi=0.3, seed=18, intruders=bodies, **kw)
        assert sim.state.la[k.LA_ON] == 0  # N = 600: off by default
        sim.state.la[k.LA_ON] = on
        sim.run(collisions=30_000)
        if on:  # the cursor did walk the calendar (driven: within the last bath step)
            assert sim.state.la[k.LA_BIN] > (hints.LA_START if driven else 100)
        runs.append(sim)
    a, b = runs
    assert a.time == b.time
    np.testing.assert_array_equal(a.positions(), b.positions())
    np.testing.assert_array_equal(a.velocities(), b.velocities())
    np.testing.assert_array_equal(a.state.impulse, b.state.impulse)
    np.testing.assert_array_equal(a.state.counters, b.state.counters)
    for name in ("pf", "pint", "qhead", "qmeta", "cell_head"):
        np.testing.assert_array_equal(getattr(a.state, name), getattr(b.state, name))


def test_the_look_ahead_is_on_for_large_n_and_the_calendar_only():
    from drivengas.md.state import LOOK_AHEAD_MIN_PARTICLES

    side = math.sqrt(LOOK_AHEAD_MIN_PARTICLES * math.pi / 0.1)
    for queue, on in (("calendar", 1), ("heap", 0)):
        sim = Simulation(side, LOOK_AHEAD_MIN_PARTICLES, seed=19, queue=queue)
        assert sim.state.la[k.LA_ON] == on
        # a checkpoint's state decides the same way
        assert State.from_arrays(sim.state.to_arrays()).la[k.LA_ON] == on


def test_intruders_straddling_the_periodic_boundary():
    # both shapes cross x = 0 and y = 0: cell lists and nearest images must wrap
    bodies = [Disk(1.0, 2.0, 4.0), Ellipse(20.0, 39.0, 6.0, 2.0, 0.5)]
    sim = Simulation(40.0, phi=0.35, alpha=0.9, seed=17, intruders=bodies)
    p0 = sim.state.momentum()
    for _ in range(4):
        sim.run(collisions=15_000)
        sim.check_no_overlap()
    assert np.all(np.abs(sim.state.impulse) > 0)
    np.testing.assert_allclose(sim.state.momentum() - p0, -sim.state.impulse.sum(axis=0), atol=1e-9)


@pytest.mark.parametrize("shape", ["disk", "ellipse"])
def test_single_disk_hits_intruder_at_the_predicted_time(shape):
    # one disk flying at an intruder (the other far away, at rest): the engine's
    # collision time, velocity and impulse against the naive references
    from tests.md import naive

    if shape == "disk":
        body = Disk(20.0, 20.0, 5.0)
    else:
        body = Ellipse(20.0, 20.0, 6.0, 2.0, 0.6)
    start = np.array([[5.0, 17.0], [35.0, 35.0]])
    v = np.array([[1.5, 0.4], [0.0, 0.0]])
    sim = Simulation(40.0, 2, intruders=[body], positions=start, velocities=v, alpha_wall=0.7)
    r0 = start[0] - [body.x, body.y]
    if shape == "disk":
        t_ref = naive.pair_time(r0, v[0], body.radius + 1.0)
    else:
        t_ref = naive.ellipse_time(r0, v[0], body.a, body.b, body.theta, 1.0, 20.0)
    assert np.isfinite(t_ref)
    sim.run(time=t_ref - 1e-6)
    assert sim.state.counters[k.C_WALL] == 0
    sim.run(time=2e-6)
    assert sim.state.counters[k.C_WALL] == 1
    # the impulse: m (v - v') along the contact normal, as the naive rule gives
    p = r0 + v[0] * t_ref
    if shape == "disk":
        normal = p / np.linalg.norm(p)
    else:
        d0 = naive.ellipse_point_distance(p, body.a, body.b, body.theta)
        eps = 1e-6
        grad = [
            (naive.ellipse_point_distance(p + dx, body.a, body.b, body.theta) - d0) / eps
            for dx in (np.array([eps, 0]), np.array([0, eps]))
        ]
        normal = np.array(grad) / np.linalg.norm(grad)
    v_new, impulse, _ = naive.wall_collision(p, v[0], None, 0.7, normal=normal)
    np.testing.assert_allclose(sim.velocities()[0], v_new, atol=1e-5)
    np.testing.assert_allclose(sim.state.impulse[0], impulse, atol=1e-5)


def test_overlapping_user_positions_are_refused():
    with pytest.raises(ValueError, match="overlap"):
        Simulation(20.0, 2, positions=[[5.0, 5.0], [6.0, 5.0]])


@pytest.mark.parametrize("phi", [0.3, 0.6])
def test_stress_thin_ellipses_driven_never_overlap(phi):
    # sharp ellipse tips (tip curvature radius b^2 / a < R), dense gas, driven
    bodies = [
        Ellipse(20.0, 20.0, 8.0, 1.0, 0.3),
        Ellipse(5.0, 35.0, 3.0, 0.5, 2.0),
        Disk(32.0, 8.0, 2.0),
    ]
    sim = Simulation(40.0, phi=phi, alpha=0.8, noise=1.0, dt=0.2, seed=5, intruders=bodies)
    for _ in range(20):
        r = sim.run(collisions=20_000)
        sim.check_no_overlap()
        assert abs(r.energy_balance) < 1e-11 * (r.energy_injected + r.energy_start)
    c = sim.state.counters
    assert c[k.C_ELLIPSE] == 0 and c[k.C_WALL] > 10_000


_COUNT_SIGNATURES = """
import json, numba
from drivengas.geometry import Disk, Ellipse
from drivengas.md import Simulation
from drivengas.md._kernels import (
    bath, calendar, cells, collision, engine, heap, hints, links, pcg64, predict
)
intruders = (Disk(15.0, 30.0, 4.0), Ellipse(45.0, 30.0, 5.0, 3.0, 0.3))
Simulation(60.0, 100, alpha=0.8, noise=0.1, intruders=intruders, seed=1).compile()
counts = {}
for module in (bath, calendar, cells, collision, engine, heap, hints, links, pcg64, predict):
    for name, f in vars(module).items():
        if isinstance(f, numba.core.registry.CPUDispatcher) and f.__module__ == module.__name__:
            counts[module.__name__.rsplit(".", 1)[1] + "." + name] = len(f.signatures)
print(json.dumps(counts))
"""


@pytest.mark.slow
def test_every_helper_of_the_event_loop_is_compiled_once(tmp_path):
    # A helper called with a literal (-1, True) or an int32 index where another
    # call site passes an int64 is compiled once more: 74 signatures made the
    # first compilation 37 s instead of 20 s (docs/developer/engine.md).  A fresh
    # numba cache, so that every helper is compiled here.
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    proc = subprocess.run(
        [sys.executable, "-c", _COUNT_SIGNATURES], env=env, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    counts = json.loads(proc.stdout)
    assert counts["engine.run_events"] == 1
    assert counts["predict.predict"] == 1  # compiled, not loaded: the check means something
    # the list links once per list (cells, calendar buckets): their columns are literals
    expected = {"links.link": 2, "links.unlink": 2, "links.unlink_cold": 2}
    assert {name: n for name, n in counts.items() if n > 1} == expected

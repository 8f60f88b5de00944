"""The event queue on its own, against two layouts that were tried instead: one JSON line each.

    PYTHONPATH=src python benchmarks/queue.py [--sizes 3000,1000000] [--events 3000000]

A synthetic event stream with the engine's statistics stands in for the
event loop: N particles, each with one pending event; the earliest is
popped and rescheduled an exponential time later (mean 1/1.5 mean free
times, which gives the engine's ~6 events per calendar bin at its default
bin width of 4 t_mf / N), and every third pop (a collision) also
reschedules a random second particle.  The queues:

- ``list``: the package's calendar queue (:mod:`drivengas.md._kernels.calendar`),
  each bucket a doubly linked list threaded through the particles' own
  rows (keys in 64-byte float rows, links in 48-byte int rows, as in the
  engine);
- ``blocks``: each bucket a chain of 64-byte blocks of five (key, particle)
  entries, so that a bucket scan reads one or two cache lines instead of
  following links through scattered particle rows; removal finds the
  particle in its bucket's blocks and moves the bucket's last entry into
  the hole;
- ``front``: the list calendar, but the current bin's entries are moved
  into a small array when the bin becomes current, so that a pop scans
  that array instead of walking the bucket's list again.

Each line gives ``ns_per_event`` (CPU time per pop with its 1.33
reschedulings, the cost of the random numbers subtracted) and
``ratio_to_list``; all three queues must pop the same event times (checked,
``same_times``).  The measured numbers and what they mean are in
``benchmarks/README.md`` (fourth round): neither alternative beats the list.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from drivengas.md._kernels._jit import jit
from drivengas.md._kernels.calendar import cq_fill, cq_top, cq_update

INF = math.inf
RATE = 1.5  # events per particle per mean free time (t_mf = 1 here)
WIDTH = 4.0  # calendar bin width [t_mf / N], the engine's default
PER_BLOCK = 5  # (key, particle) entries in one 64-byte block
IN_FRONT = -2  # list link of a particle whose entry sits in the front array


# ---- blocks: bucket = chain of 64-byte blocks --------------------------------
# block storage: int32 (n_blocks, 16); float64 view columns 0-4 keys,
# int32 columns 10-14 particles, column 15 the next block.  bhead[b] =
# (first block, entries used in it); only the first block of a chain is
# partly filled.  bmeta (int64): 0 current bin, 1 free blocks on the stack.


@jit(inline="always")
def _blocks_link(i, key, bhead, bkey, bid, free, bmeta, qkey, inv_w):
    qkey[i] = key
    b = int(key * inv_w) & (bhead.shape[0] - 1)
    h = bhead[b, 0]
    used = bhead[b, 1]
    if used == PER_BLOCK or h < 0:
        top = bmeta[1] - 1
        new = free[top]
        bmeta[1] = top
        bid[new, 15] = h
        h = new
        used = 0
        bhead[b, 0] = h
    bkey[h, used] = key
    bid[h, 10 + used] = i
    bhead[b, 1] = used + 1


@jit(inline="always")
def _blocks_unlink(i, bhead, bkey, bid, free, bmeta, qkey, inv_w):
    b = int(qkey[i] * inv_w) & (bhead.shape[0] - 1)
    h = bhead[b, 0]
    used = bhead[b, 1]
    blk = h
    m = used
    slot = -1
    while True:
        for q in range(m):
            slot = q if bid[blk, 10 + q] == i else slot
        if slot >= 0:
            break
        blk = bid[blk, 15]
        m = PER_BLOCK
    used -= 1
    bkey[blk, slot] = bkey[h, used]
    bid[blk, 10 + slot] = bid[h, 10 + used]
    if used == 0:
        free[bmeta[1]] = h
        bmeta[1] += 1
        nxt = bid[h, 15]
        bhead[b, 0] = nxt
        bhead[b, 1] = PER_BLOCK if nxt >= 0 else 0
    else:
        bhead[b, 1] = used


@jit(inline="always")
def _blocks_top(bhead, bkey, bid, bmeta, inv_w):
    # the stream never runs dry and never leaves a year empty
    B = bmeta[0]
    while True:
        best = INF
        found = -1
        b_end = B + 1.0
        blk = bhead[B & (bhead.shape[0] - 1), 0]
        m = bhead[B & (bhead.shape[0] - 1), 1]
        while blk >= 0:
            for q in range(m):
                key = bkey[blk, q]
                take = (key < best) & (key * inv_w < b_end)
                best = key if take else best
                found = bid[blk, 10 + q] if take else found
            blk = bid[blk, 15]
            m = PER_BLOCK
        if found >= 0:
            bmeta[0] = B
            return found, best
        B += 1


# ---- front: the current bin's entries in a small array ----------------------
# fmeta: 0 current bin, 1 entries in the front, 2 set if the front ever
# was full (the stream's times are then wrong, and the run is rejected).


@jit(inline="always")
def _list_unlink(i, qhead, qlink, qkey, inv_w):
    nxt = qlink[i, 0]
    prv = qlink[i, 1]
    if prv >= 0:
        qlink[prv, 0] = nxt
    else:
        qhead[int(qkey[i] * inv_w) & (qhead.shape[0] - 1)] = nxt
    if nxt >= 0:
        qlink[nxt, 1] = prv


@jit(inline="always")
def _front_link(i, key, qhead, qlink, qkey, fmeta, fkey, fid, inv_w):
    qkey[i] = key
    m = fmeta[1]
    fmeta[2] |= m == fkey.shape[0]
    if (key * inv_w < fmeta[0] + 1.0) & (m < fkey.shape[0]):
        fkey[m] = key
        fid[m] = i
        fmeta[1] = m + 1
        qlink[i, 0] = IN_FRONT
        return
    b = int(key * inv_w) & (qhead.shape[0] - 1)
    h = qhead[b]
    qlink[i, 0] = h
    qlink[i, 1] = -1
    if h >= 0:
        qlink[h, 1] = i
    qhead[b] = i


@jit(inline="always")
def _front_unlink(i, qhead, qlink, qkey, fmeta, fkey, fid, inv_w):
    if qlink[i, 0] != IN_FRONT:
        _list_unlink(i, qhead, qlink, qkey, inv_w)
        return
    m = fmeta[1] - 1
    slot = 0
    for q in range(m + 1):
        slot = q if fid[q] == i else slot
    fkey[slot] = fkey[m]
    fid[slot] = fid[m]
    fmeta[1] = m


@jit(inline="always")
def _front_top(qhead, qlink, qkey, fmeta, fkey, fid, inv_w):
    while fmeta[1] == 0:
        # the next bin becomes current: move its entries out of its list
        B = fmeta[0] + 1
        fmeta[0] = B
        j = qhead[B & (qhead.shape[0] - 1)]
        m = 0
        while j >= 0:
            nxt = qlink[j, 0]
            fmeta[2] |= m == fkey.shape[0]
            if (qkey[j] * inv_w < B + 1.0) & (m < fkey.shape[0]):
                _list_unlink(j, qhead, qlink, qkey, inv_w)
                fkey[m] = qkey[j]
                fid[m] = j
                qlink[j, 0] = IN_FRONT
                m += 1
            j = nxt
        fmeta[1] = m
    best = INF
    found = -1
    for q in range(fmeta[1]):
        key = fkey[q]
        take = key < best
        best = key if take else best
        found = fid[q] if take else found
    return found, best


# ---- the event streams -------------------------------------------------------


@jit
def _stream_list(qhead, qlink, qkey, qmeta, inv_w, n_events, rng, times):
    n = qkey.shape[0]
    for s in range(n_events):
        i, t = cq_top(qhead, qlink, qkey, qmeta, inv_w, 2**62)
        times[s % times.shape[0]] = t
        cq_update(i, t + rng.exponential(1.0 / RATE), qhead, qlink, qkey, inv_w)
        if s % 3 == 0:
            j = int(rng.random() * n)
            cq_update(j, t + rng.exponential(1.0 / RATE), qhead, qlink, qkey, inv_w)


@jit
def _stream_blocks(bhead, bkey, bid, free, bmeta, qkey, inv_w, n_events, rng, times):
    n = qkey.shape[0]
    for s in range(n_events):
        i, t = _blocks_top(bhead, bkey, bid, bmeta, inv_w)
        times[s % times.shape[0]] = t
        _blocks_unlink(i, bhead, bkey, bid, free, bmeta, qkey, inv_w)
        _blocks_link(i, t + rng.exponential(1.0 / RATE), bhead, bkey, bid, free, bmeta, qkey, inv_w)
        if s % 3 == 0:
            j = int(rng.random() * n)
            _blocks_unlink(j, bhead, bkey, bid, free, bmeta, qkey, inv_w)
            _blocks_link(
                j, t + rng.exponential(1.0 / RATE), bhead, bkey, bid, free, bmeta, qkey, inv_w
            )


@jit
def _stream_front(qhead, qlink, qkey, fmeta, fkey, fid, inv_w, n_events, rng, times):
    n = qkey.shape[0]
    for s in range(n_events):
        i, t = _front_top(qhead, qlink, qkey, fmeta, fkey, fid, inv_w)
        times[s % times.shape[0]] = t
        _front_unlink(i, qhead, qlink, qkey, fmeta, fkey, fid, inv_w)
        _front_link(i, t + rng.exponential(1.0 / RATE), qhead, qlink, qkey, fmeta, fkey, fid, inv_w)
        if s % 3 == 0:
            j = int(rng.random() * n)
            _front_unlink(j, qhead, qlink, qkey, fmeta, fkey, fid, inv_w)
            _front_link(
                j, t + rng.exponential(1.0 / RATE), qhead, qlink, qkey, fmeta, fkey, fid, inv_w
            )


@jit
def _stream_random_numbers(n, n_events, rng):
    # the same draws without a queue: their cost is subtracted
    acc = 0.0
    for s in range(n_events):
        acc += rng.exponential(1.0 / RATE)
        if s % 3 == 0:
            acc += int(rng.random() * n) + rng.exponential(1.0 / RATE)
    return acc


def _engine_rows(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Keys and links as strided views into engine-like particle rows."""
    pf = np.zeros((n, 8))
    pint = np.zeros((n, 12), dtype=np.int32)
    return pf[:, 7], pint[:, 10:12]


def _cpu(run) -> float:
    t0 = time.process_time()
    run()
    return time.process_time() - t0


def measure(n: int, n_events: int) -> list[dict]:
    inv_w = n / WIDTH
    n_buckets = 1 << max(int(n - 1).bit_length(), 4)  # as the engine sizes it
    keys0 = np.random.default_rng(1).exponential(1.0 / RATE, n)
    warm, seed = 10 * n, 2
    keep = min(n_events, 1 << 18)
    _stream_random_numbers(n, 10, np.random.default_rng(1))
    rng_cost = _cpu(lambda: _stream_random_numbers(n, n_events, np.random.default_rng(seed)))

    qkey, qlink = _engine_rows(n)
    qhead = np.full(n_buckets, -1, dtype=np.int32)
    qmeta = np.zeros(1, dtype=np.int64)
    cq_fill(0.0, keys0, qhead, qlink, qkey, qmeta, inv_w)
    times_list = np.zeros(keep)
    _stream_list(qhead, qlink, qkey, qmeta, inv_w, warm, np.random.default_rng(1), times_list)
    cpu_list = _cpu(
        lambda: _stream_list(
            qhead, qlink, qkey, qmeta, inv_w, n_events, np.random.default_rng(seed), times_list
        )
    )

    qkey, _ = _engine_rows(n)
    store = np.zeros((n + 1, 16), dtype=np.int32)  # at most one block per entry
    bhead = np.zeros((n_buckets, 2), dtype=np.int32)
    bhead[:, 0] = -1
    free = np.arange(n, -1, -1, dtype=np.int32)
    bmeta = np.array([0, n + 1], dtype=np.int64)
    bkey, bid = store.view(np.float64), store
    for i in range(n):  # fill in particle order, as cq_fill does
        _blocks_link_py(i, keys0[i], bhead, bkey, bid, free, bmeta, qkey, inv_w)
    times_blocks = np.zeros(keep)
    _stream_blocks(
        bhead, bkey, bid, free, bmeta, qkey, inv_w, warm, np.random.default_rng(1), times_blocks
    )
    cpu_blocks = _cpu(
        lambda: _stream_blocks(
            bhead,
            bkey,
            bid,
            free,
            bmeta,
            qkey,
            inv_w,
            n_events,
            np.random.default_rng(seed),
            times_blocks,
        )
    )

    qkey, qlink = _engine_rows(n)
    qhead = np.full(n_buckets, -1, dtype=np.int32)
    fmeta = np.zeros(3, dtype=np.int64)
    fkey = np.zeros(256)
    fid = np.zeros(256, dtype=np.int32)
    for i in range(n):
        _front_link_py(i, keys0[i], qhead, qlink, qkey, fmeta, fkey, fid, inv_w)
    times_front = np.zeros(keep)
    _stream_front(
        qhead, qlink, qkey, fmeta, fkey, fid, inv_w, warm, np.random.default_rng(1), times_front
    )
    cpu_front = _cpu(
        lambda: _stream_front(
            qhead,
            qlink,
            qkey,
            fmeta,
            fkey,
            fid,
            inv_w,
            n_events,
            np.random.default_rng(seed),
            times_front,
        )
    )
    if fmeta[2]:
        raise RuntimeError("the front array was full at some pop: enlarge it")

    lines = []
    base = (cpu_list - rng_cost) / n_events
    for name, cpu, times in (
        ("list", cpu_list, times_list),
        ("blocks", cpu_blocks, times_blocks),
        ("front", cpu_front, times_front),
    ):
        per_event = (cpu - rng_cost) / n_events
        lines.append(
            {
                "queue": name,
                "n_particles": n,
                "events": n_events,
                "ns_per_event": round(per_event * 1e9, 1),
                "ratio_to_list": round(per_event / base, 3),
                "same_times": bool(np.array_equal(times, times_list)),
            }
        )
    return lines


@jit
def _blocks_link_py(i, key, bhead, bkey, bid, free, bmeta, qkey, inv_w):
    _blocks_link(i, key, bhead, bkey, bid, free, bmeta, qkey, inv_w)


@jit
def _front_link_py(i, key, qhead, qlink, qkey, fmeta, fkey, fid, inv_w):
    _front_link(i, key, qhead, qlink, qkey, fmeta, fkey, fid, inv_w)


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default="3000,1000000", help="particle numbers, comma-separated")
    p.add_argument("--events", type=int, default=3_000_000, help="pops timed per queue")
    args = p.parse_args(argv)
    for n in (int(float(s)) for s in args.sizes.split(",")):
        for line in measure(n, args.events):
            print(json.dumps(line), flush=True)


if __name__ == "__main__":
    main()

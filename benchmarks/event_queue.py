"""The event queue on its own, against three layouts that were tried instead: one JSON line each.

    PYTHONPATH=src python benchmarks/event_queue.py [--sizes 3000,1000000] [--events 3000000]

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
  that array instead of walking the bucket's list again;
- ``ladder``: a two-tier calendar with lazy deletion, whose writes stay in
  a few hundred kilobytes.  Bins of the same width are grouped into
  windows of ``LADDER_NF`` bins; the current window's bins are singly
  linked lists of compact (key, particle) entries; a later event is
  appended to the tail block of one of ``LADDER_NC`` coarse buckets, one
  per window ahead (a ring; beyond it, a far list re-read once per turn);
  when a window is used up, the next one's bucket is poured into the fine
  lists in one pass.  An update never unlinks: the old entry stays and is
  dropped when it is poured or scanned, as its key is no longer the
  particle's.

Each line gives ``ns_per_event`` (CPU time per pop with its 1.33
reschedulings, the cost of the random numbers subtracted) and
``ratio_to_list``; all three queues must pop the same event times (checked,
``same_times``).  The measured numbers and what they mean are in
``benchmarks/README.md`` (fourth round): neither ``blocks`` nor ``front``
beats the list; ``ladder`` does at N = 10^6, on its own, but not in the
engine (twelfth round).
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np

from drivengas.md._kernels._jit import fixed_rows, jit
from drivengas.md._kernels.calendar import (
    QKEY,
    QNEXT,
    _cq_link,
    _cq_unlink,
    cq_fill,
    cq_top,
    cq_update,
)
from drivengas.md._kernels.engine import PF_COLS, PINT_COLS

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
def _front_link(i, key, qhead, pint, pf, fmeta, fkey, fid, inv_w):
    pf[i, QKEY] = key
    m = fmeta[1]
    fmeta[2] |= m == fkey.shape[0]
    if (key * inv_w < fmeta[0] + 1.0) & (m < fkey.shape[0]):
        fkey[m] = key
        fid[m] = i
        fmeta[1] = m + 1
        pint[i, QNEXT] = IN_FRONT
        return
    _cq_link(i, key, qhead, pint, pf, inv_w)


@jit(inline="always")
def _front_unlink(i, qhead, pint, pf, fmeta, fkey, fid, inv_w):
    if pint[i, QNEXT] != IN_FRONT:
        _cq_unlink(i, qhead, pint, pf, inv_w, False)
        return
    m = fmeta[1] - 1
    slot = 0
    for q in range(m + 1):
        slot = q if fid[q] == i else slot
    fkey[slot] = fkey[m]
    fid[slot] = fid[m]
    fmeta[1] = m


@jit(inline="always")
def _front_top(qhead, pint, pf, fmeta, fkey, fid, inv_w):
    while fmeta[1] == 0:
        # the next bin becomes current: move its entries out of its list
        B = fmeta[0] + 1
        fmeta[0] = B
        j = qhead[B & (qhead.shape[0] - 1)]
        m = 0
        while j >= 0:
            nxt = pint[j, QNEXT]
            fmeta[2] |= m == fkey.shape[0]
            if (pf[j, QKEY] * inv_w < B + 1.0) & (m < fkey.shape[0]):
                _cq_unlink(j, qhead, pint, pf, inv_w, False)
                fkey[m] = pf[j, QKEY]
                fid[m] = j
                pint[j, QNEXT] = IN_FRONT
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


# ---- ladder: two tiers, lazy deletion ----------------------------------------
# fine tier (the current window): heads lfhead (LADDER_NF), entries lfkey,
# lfent (particle, next); coarse tier: lchead (LADDER_NC + 1, 3) = (first
# block, tail block, entries in the tail), blocks lbkey, lbid (nblk,
# LADDER_E), lblink (nblk, 2) = (next block, free stack).  lmeta (int64):
# 0 current bin, 1 current window, 2 fine entries used, 3 free blocks, 4 set
# if the blocks or the fine entries ever ran out (the run is then rejected).
LADDER_NF_LOG = 11
LADDER_NF = 1 << LADDER_NF_LOG  # bins per window (1024-4096: within noise)
LADDER_NC = 1024  # coarse buckets in the ring (256-4096: within noise)
LADDER_E = 64  # entries per coarse block


@jit(inline="always")
def _ladder_append(bucket, key, i, lchead, lbkey, lbid, lblink, lmeta):
    tail = lchead[bucket, 1]
    used = lchead[bucket, 2]
    if (tail < 0) | (used == LADDER_E):
        top = lmeta[3] - 1
        if top < 0:  # out of blocks: the run is rejected (lmeta[4])
            lmeta[4] = 1
            return
        new = lblink[top, 1]
        lmeta[3] = top
        lblink[new, 0] = -1
        if tail < 0:
            lchead[bucket, 0] = new
        else:
            lblink[tail, 0] = new
        lchead[bucket, 1] = new
        tail = new
        used = 0
    lbkey[tail, used] = key
    lbid[tail, used] = i
    lchead[bucket, 2] = used + 1


@jit(inline="always")
def _ladder_push(fb, key, i, lfhead, lfkey, lfent, lmeta):
    m = lmeta[2]
    if m == lfkey.shape[0]:  # out of fine entries: the run is rejected (lmeta[4])
        lmeta[4] = 1
        return
    lfkey[m] = key
    lfent[m, 0] = i
    lfent[m, 1] = lfhead[fb]
    lfhead[fb] = m
    lmeta[2] = m + 1


@jit(inline="always")
def _ladder_place(i, key, q):
    lfhead, lfkey, lfent, lchead, lbkey, lbid, lblink, lmeta, qkey, inv_w = q
    b = int(key * inv_w)
    ahead = (b >> LADDER_NF_LOG) - lmeta[1]
    if ahead == 0:
        _ladder_push(b & (LADDER_NF - 1), key, i, lfhead, lfkey, lfent, lmeta)
    else:
        bucket = (b >> LADDER_NF_LOG) & (LADDER_NC - 1) if ahead < LADDER_NC else LADDER_NC
        _ladder_append(bucket, key, i, lchead, lbkey, lbid, lblink, lmeta)


@jit(inline="always")
def _ladder_update(i, key, q):
    qkey = q[8]
    qkey[i] = key
    _ladder_place(i, key, q)


@jit(inline="always")
def _ladder_pour(bucket, into_fine, q):
    lfhead, lfkey, lfent, lchead, lbkey, lbid, lblink, lmeta, qkey, inv_w = q
    blk = lchead[bucket, 0]
    used = lchead[bucket, 2]
    lchead[bucket, 0] = -1
    lchead[bucket, 1] = -1
    lchead[bucket, 2] = 0
    while blk >= 0:
        nxt = lblink[blk, 0]
        for s in range(LADDER_E if nxt >= 0 else used):
            key = lbkey[blk, s]
            i = lbid[blk, s]
            if qkey[i] == key:  # a stale entry is dropped here
                if into_fine:
                    fb = int(key * inv_w) & (LADDER_NF - 1)
                    _ladder_push(fb, key, i, lfhead, lfkey, lfent, lmeta)
                else:
                    _ladder_place(i, key, q)
        lblink[lmeta[3], 1] = blk
        lmeta[3] += 1
        blk = nxt


@jit(inline="always")
def _ladder_top(q):
    # the stream never runs dry
    lfhead, lfkey, lfent, lchead, lbkey, lbid, lblink, lmeta, qkey, inv_w = q
    B = lmeta[0]
    while True:
        fb = B & (LADDER_NF - 1)
        best = INF
        found = -1
        prev = -1
        e = lfhead[fb]
        while e >= 0:
            key = lfkey[e]
            i = lfent[e, 0]
            nxt = lfent[e, 1]
            if qkey[i] == key:
                take = key < best
                best = key if take else best
                found = i if take else found
                prev = e
            elif prev < 0:  # stale: unlinked
                lfhead[fb] = nxt
            else:
                lfent[prev, 1] = nxt
            e = nxt
        if found >= 0:
            lmeta[0] = B
            return found, best
        B += 1
        lmeta[0] = B
        if (B & (LADDER_NF - 1)) == 0:  # the next window: pour its bucket
            W = lmeta[1] + 1
            lmeta[1] = W
            lfhead[:] = -1
            lmeta[2] = 0
            if (W & (LADDER_NC - 1)) == 0:  # once per turn of the ring
                _ladder_pour(LADDER_NC, False, q)
            _ladder_pour(W & (LADDER_NC - 1), True, q)


@jit(inline="always")
def _ladder_top_of(q):
    return _ladder_top(q)


def _ladder_queue(n: int, inv_w: float, keys: np.ndarray) -> tuple:
    """A filled ladder; its keys, the truth its entries are checked against, in engine rows.

    As the list's: in the 64-byte rows of ``pf`` (a strided view of its
    ``QKEY`` column), so that a test for a stale entry reads a particle's
    row as it would in the engine.
    """
    nblk = 4 * n // LADDER_E + 2 * (LADDER_NC + 1) + 16
    fcap = max(1 << 16, n // 2)
    lchead = np.full((LADDER_NC + 1, 3), -1, dtype=np.int32)
    lchead[:, 2] = 0
    lblink = np.full((nblk, 2), -1, dtype=np.int32)
    lblink[:, 1] = np.arange(nblk)
    q = (
        np.full(LADDER_NF, -1, dtype=np.int32), np.zeros(fcap), np.zeros((fcap, 2), dtype=np.int32),
        lchead, np.zeros((nblk, LADDER_E)), np.zeros((nblk, LADDER_E), dtype=np.int32), lblink,
        np.array([0, 0, 0, nblk, 0], dtype=np.int64), _engine_rows(n)[0][:, QKEY], inv_w,
    )  # fmt: skip
    _fill_ladder(keys, q)
    return q


@jit
def _fill_ladder(keys, q):
    for i in range(keys.shape[0]):
        _ladder_update(i, keys[i], q)


# ---- the event streams -------------------------------------------------------
# Each queue is a state tuple with top(state) -> (particle, time) and
# update(i, key, state); one loop drives them all, so every queue sees the
# same draws in the same order.


@jit(inline="always")
def _list_top(q):
    qhead, pint, pf, qmeta, inv_w = q
    # constant row widths, as in the engine (free: only the view's shape changes)
    return cq_top(qhead, fixed_rows(pint, PINT_COLS), fixed_rows(pf, PF_COLS), qmeta, inv_w, 2**62)


@jit(inline="always")
def _list_update(i, key, q):
    qhead, pint, pf, _, inv_w = q
    # the engine's unlink for a cached bucket (its form for a cold one: cold=True)
    cq_update(i, key, qhead, fixed_rows(pint, PINT_COLS), fixed_rows(pf, PF_COLS), inv_w, False)


@jit(inline="always")
def _blocks_top_of(q):
    bhead, bkey, bid, _, bmeta, _, inv_w = q
    return _blocks_top(bhead, bkey, bid, bmeta, inv_w)


@jit(inline="always")
def _blocks_update(i, key, q):
    bhead, bkey, bid, free, bmeta, qkey, inv_w = q
    _blocks_unlink(i, bhead, bkey, bid, free, bmeta, qkey, inv_w)
    _blocks_link(i, key, bhead, bkey, bid, free, bmeta, qkey, inv_w)


@jit(inline="always")
def _front_top_of(q):
    qhead, pint, pf, fmeta, fkey, fid, inv_w = q
    pint = fixed_rows(pint, PINT_COLS)
    return _front_top(qhead, pint, fixed_rows(pf, PF_COLS), fmeta, fkey, fid, inv_w)


@jit(inline="always")
def _front_update(i, key, q):
    qhead, pint, pf, fmeta, fkey, fid, inv_w = q
    pint = fixed_rows(pint, PINT_COLS)
    pf = fixed_rows(pf, PF_COLS)
    _front_unlink(i, qhead, pint, pf, fmeta, fkey, fid, inv_w)
    _front_link(i, key, qhead, pint, pf, fmeta, fkey, fid, inv_w)


@jit(inline="always")
def _no_top(q):
    return 0, 0.0


@jit(inline="always")
def _no_update(i, key, q):
    pass


def _stream_of(top, update):
    """The event stream on one queue, compiled with its ``top`` and ``update`` inlined."""

    @jit
    def stream(q, n, n_events, rng, times):
        for s in range(n_events):
            i, t = top(q)
            times[s % times.shape[0]] = t
            update(i, t + rng.exponential(1.0 / RATE), q)
            if s % 3 == 0:  # a collision: the partner gets a new event too
                update(int(rng.random() * n), t + rng.exponential(1.0 / RATE), q)

    return stream


STREAMS = {
    "list": _stream_of(_list_top, _list_update),
    "blocks": _stream_of(_blocks_top_of, _blocks_update),
    "front": _stream_of(_front_top_of, _front_update),
    "ladder": _stream_of(_ladder_top_of, _ladder_update),
    # the same draws without a queue: their cost is subtracted
    "none": _stream_of(_no_top, _no_update),
}


def _engine_rows(n: int) -> tuple[np.ndarray, np.ndarray]:
    """The engine's particle rows (float64, int32), in which the list queues keep their data."""
    return np.zeros((n, PF_COLS)), np.zeros((n, PINT_COLS), dtype=np.int32)


def measure(n: int, n_events: int) -> list[dict]:
    inv_w = n / WIDTH
    n_buckets = 1 << max(int(n - 1).bit_length(), 4)  # as the engine sizes it
    keys0 = np.random.default_rng(1).exponential(1.0 / RATE, n)
    keep = min(n_events, 1 << 18)

    pf, pint = _engine_rows(n)
    qhead = np.full(n_buckets, -1, dtype=np.int32)
    work = np.zeros(n, dtype=np.int32)
    cq_fill(0.0, keys0, qhead, pint, pf, np.zeros(1, dtype=np.int64), inv_w, work)
    queues = {"list": (qhead, pint, pf, np.zeros(1, dtype=np.int64), inv_w)}

    qkey = _engine_rows(n)[0][:, QKEY]
    store = np.zeros((n + 1, 16), dtype=np.int32)  # at most one block per entry
    bhead = np.zeros((n_buckets, 2), dtype=np.int32)
    bhead[:, 0] = -1
    free = np.arange(n, -1, -1, dtype=np.int32)
    bmeta = np.array([0, n + 1], dtype=np.int64)
    queues["blocks"] = (bhead, store.view(np.float64), store, free, bmeta, qkey, inv_w)
    _fill_blocks(keys0, queues["blocks"])  # in particle order, as cq_fill does

    pf, pint = _engine_rows(n)
    fmeta = np.zeros(3, dtype=np.int64)
    queues["front"] = (
        np.full(n_buckets, -1, dtype=np.int32), pint, pf, fmeta,
        np.zeros(256), np.zeros(256, dtype=np.int32), inv_w,
    )  # fmt: skip
    _fill_front(keys0, queues["front"])
    queues["ladder"] = _ladder_queue(n, inv_w, keys0)
    queues["none"] = queues["list"]  # untouched by the null stream

    cpu, times = {}, {}
    for name, q in queues.items():
        times[name] = np.zeros(keep)
        STREAMS[name](q, n, 10 * n, np.random.default_rng(1), times[name])  # warm-up
        start = time.process_time()
        STREAMS[name](q, n, n_events, np.random.default_rng(2), times[name])
        cpu[name] = time.process_time() - start
    if fmeta[2]:
        raise RuntimeError("the front array was full at some pop: enlarge it")
    if queues["ladder"][7][4]:
        raise RuntimeError("the ladder ran out of blocks or fine entries: enlarge them")

    lines = []
    per_event = {
        name: (cpu[name] - cpu["none"]) / n_events for name in ("list", "blocks", "front", "ladder")
    }
    for name, value in per_event.items():
        lines.append(
            {
                "queue": name,
                "n_particles": n,
                "events": n_events,
                "ns_per_event": round(value * 1e9, 1),
                "ratio_to_list": round(value / per_event["list"], 3),
                "same_times": bool(np.array_equal(times[name], times["list"])),
            }
        )
    return lines


@jit
def _fill_blocks(keys, q):
    bhead, bkey, bid, free, bmeta, qkey, inv_w = q
    for i in range(keys.shape[0]):
        _blocks_link(i, keys[i], bhead, bkey, bid, free, bmeta, qkey, inv_w)


@jit
def _fill_front(keys, q):
    qhead, pint, pf, fmeta, fkey, fid, inv_w = q
    for i in range(keys.shape[0]):
        _front_link(i, keys[i], qhead, pint, pf, fmeta, fkey, fid, inv_w)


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

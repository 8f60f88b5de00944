"""Event queue: a calendar queue (Brown 1988) indexed by particle, O(1) per operation.

Contract: particle i's event time ``pf[i, QKEY]`` falls in the absolute bin
B = floor(key / w) and the particle sits in the doubly linked list of bucket
B mod nb (``qhead`` and the links ``pint[i, QNEXT]``, ``pint[i, QPREV]``);
key = inf means no event (not in any list).  ``pf`` and ``pint`` are the
engine's particle rows (:mod:`.layout`): the queue keeps its data there.
The bin is recomputed from the key when needed rather than stored.
:func:`cq_top` returns the particle with the earliest event without removing
it; :func:`cq_update` moves a particle to its new key; :func:`cq_fill`
rebuilds the queue in O(N + nb).  ``qmeta[0]`` is the current bin.

The number of buckets nb is a power of two (``mask = nb - 1``) of the order of
N and the width w a few mean times between events, so a bucket holds ~1 event
of the current "year" and a pop scans a handful of entries.  Ties are broken
by list order, so the queue is deterministic.

Why links through the particle rows (:mod:`.links`): an unlink or a link is a few stores,
which the core does not wait on, and the re-walks of the current bucket hit
the cache.  Buckets of compact (key, particle) blocks were 1.2-1.9x slower,
and moving the current bin into a small array gained nothing beyond noise
(``docs/developer/engine.md``, the queue measured on its own).
"""

from __future__ import annotations

import math

from numba import int64, uint64

from ._jit import jit, prefetch
from .layout import QKEY, QNEXT, QPREV
from .links import link, unlink, unlink_cold

INF = math.inf


@jit(inline="always")
def _bucket(key, qhead, inv_w):
    # the bucket of a finite key: its absolute bin modulo the (power of two) nb
    return int(key * inv_w) & (qhead.shape[0] - 1)


@jit(inline="always")
def cq_prefetch(key, qhead, inv_w):
    """Hint the caches to fetch the list head of the bucket a key will be linked into.

    For a link that follows later (:mod:`.predict` issues it before the
    neighbour scan); ``inf`` hints bucket 0, harmlessly.
    """
    prefetch(qhead, _bucket(key if key < INF else 0.0, qhead, inv_w))


@jit(inline="always")
def _cq_unlink(i, qhead, pint, pf, inv_w, cold):
    # the bucket is recomputed from the stored key: no per-particle bin array
    if pf[i, QKEY] == INF:
        return
    b = _bucket(pf[i, QKEY], qhead, inv_w)
    if cold:
        unlink_cold(i, qhead, b, pint, QNEXT, QPREV)
    else:
        unlink(i, qhead, b, pint, QNEXT, QPREV)


@jit(inline="always")
def _cq_link(i, key, qhead, pint, pf, inv_w):
    pf[i, QKEY] = key
    if key == INF:
        return
    link(i, qhead, _bucket(key, qhead, inv_w), pint, QNEXT, QPREV)


@jit(inline="always")
def cq_update(i, key, qhead, pint, pf, inv_w, cold):
    """Give particle i the event time ``key`` (``inf``: no event).

    ``cold``: i's present bucket is likely not in the cache
    (:func:`~drivengas.md._kernels.links.unlink_cold`).
    """
    _cq_unlink(i, qhead, pint, pf, inv_w, cold)
    _cq_link(i, key, qhead, pint, pf, inv_w)


@jit(inline="always")
def cq_top(qhead, pint, pf, qmeta, inv_w, b_last):
    """Find the particle with the earliest event: (particle, time), (-1, inf) if none.

    Scans the current bin's bucket for entries of this bin; moves on bin by
    bin up to bin ``b_last`` (that of the horizon: no key lies beyond it);
    after a whole empty year falls back to a direct search (rare: only when
    all remaining events are far in the future).  Stopping at the horizon
    matters in driven runs: at the end of every bath step the queue is
    empty, and the scan of a whole year (nb buckets) plus the direct search
    over N keys cost ~5 ns per particle per step.
    """
    nb = qhead.shape[0]
    mask = nb - 1
    B = qmeta[0]
    for _ in range(nb):
        if B > b_last:
            return -1, INF
        best = INF
        found = -1
        # every key lies in bin B or later (events are never in the past), so
        # "in bin B" is key * inv_w < B + 1
        b_end = B + 1.0
        j = qhead[uint64(B & mask)]
        # selects, not branches: which entry wins is unpredictable.  Their
        # condition is one compare of the larger of key - best and
        # key * inv_w - (B + 1) with 0 (keys in a bucket are finite, and
        # each difference has the sign of the exact one; a tie is not
        # taken, so ties still go by list order): on the two compares
        # ANDed, x86's float select became a branch, mispredicted on the
        # entries that win (1.07x at N = 3000, docs/developer/engine.md).
        while j >= 0:
            key = pf[j, QKEY]
            d_best = key - best
            d_bin = key * inv_w - b_end
            take = (d_best if d_best > d_bin else d_bin) < 0.0
            best = key if take else best
            found = j if take else found
            j = pint[j, QNEXT]
        if found >= 0:
            qmeta[0] = B
            return found, best
        B += 1
    best = INF
    found = -1
    for j in range(pf.shape[0]):
        if pf[j, QKEY] < best:
            best = pf[j, QKEY]
            found = j
    if found >= 0:
        qmeta[0] = int(best * inv_w)
    return found, best


@jit(inline="always")  # into the rebuild, whose rows have constant widths
def cq_fill(t, keys, qhead, pint, pf, qmeta, inv_w, work):
    """Rebuild the queue from the event times ``keys`` at time t (O(N + nb)).

    The particles with a finite key are listed first (``work``: int32, at
    least N entries), then linked in the same order: whether a key is
    finite is a coin flip in driven runs (~70 % of the particles have no
    event within a short bath step), and a branch on it was mispredicted
    on ~0.4 of the particles of each rebuild (``docs/developer/engine.md``).
    """
    qhead[:] = -1
    m = 0
    for i in range(keys.shape[0]):
        key = keys[i]
        pf[i, QKEY] = key
        work[m] = i
        m += key < INF
    for q in range(m):
        i = int64(work[q])  # int64, as at every other call: one compiled link
        link(i, qhead, _bucket(keys[i], qhead, inv_w), pint, QNEXT, QPREV)
    qmeta[0] = int(t * inv_w)

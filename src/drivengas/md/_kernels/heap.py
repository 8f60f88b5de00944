"""Event queue: a binary min-heap indexed by particle (one pending event each).

Contract: ``heap[k]`` is the particle at heap slot k, ``hkey[k]`` its event
time (stored beside it, so comparisons touch one array), ``hpos[i]`` the slot
of particle i.  :func:`heap_update` changes one particle's key in
O(log N); :func:`heapify` builds the heap from scratch in O(N).
"""

from __future__ import annotations

import numpy as np

from ._jit import jit


@jit(inline="always")
def _sift_up(p, i, key, heap, hkey, hpos):
    while p > 0:
        parent = (p - 1) >> 1
        if hkey[parent] <= key:
            break
        q = heap[parent]
        heap[p] = q
        hkey[p] = hkey[parent]
        hpos[q] = p
        p = parent
    heap[p] = i
    hkey[p] = key
    hpos[i] = p


@jit(inline="always")
def _sift_down(p, i, key, heap, hkey, hpos):
    n = heap.shape[0]
    while True:
        c = 2 * p + 1
        if c >= n:
            break
        if c + 1 < n and hkey[c + 1] < hkey[c]:
            c += 1
        if hkey[c] >= key:
            break
        q = heap[c]
        heap[p] = q
        hkey[p] = hkey[c]
        hpos[q] = p
        p = c
    heap[p] = i
    hkey[p] = key
    hpos[i] = p


@jit(inline="always")
def heap_update(i, key, heap, hkey, hpos):
    """Set particle ``i``'s event time to ``key`` and restore the heap order."""
    p = np.int64(hpos[i])  # int64, as heapify's: one compiled copy of each sift
    if key < hkey[p]:
        _sift_up(p, i, key, heap, hkey, hpos)
    else:
        _sift_down(p, i, key, heap, hkey, hpos)


@jit
def heapify(keys, heap, hkey, hpos):
    """Build the heap of all particles with event times ``keys`` (O(N), Floyd)."""
    n = keys.shape[0]
    for i in range(n):
        heap[i] = i
        hkey[i] = keys[i]
        hpos[i] = i
    for p in range((n - 2) // 2, -1, -1):
        _sift_down(p, np.int64(heap[p]), hkey[p], heap, hkey, hpos)

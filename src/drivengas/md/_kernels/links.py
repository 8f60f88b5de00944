"""Doubly linked lists threaded through the particle rows: cell lists and calendar buckets.

Contract: a list is a head slot ``heads[slot]`` (-1: empty) and, for each
member i, its next and previous member in two int32 columns of the rows
``pint`` (``next_col``, ``prev_col``; -1: none).  :func:`link` puts i at
the head of a list, :func:`unlink` (or :func:`unlink_cold`) takes it
out.  The engine's cell lists (``cell_head``) and the calendar's bucket
lists (``qhead``) are both such lists.

:func:`link` and :func:`unlink` do not branch: most lists hold about one
entry (0.31 disks per cell, 0.73 entries per bucket), so whether i heads
its list, ends it, or joins an empty one is a coin flip the branch
predictor cannot learn.  A store that is not needed goes to i's own link,
which holds that value already (1.031x at N = 3000,
``docs/developer/engine.md``).  :func:`unlink_cold` branches
on purpose, for lists whose head is likely not cached.
"""

from __future__ import annotations

from numba import int64, uint64

from ._jit import jit


@jit(inline="always")
def unlink(i, heads, slot, pint, next_col, prev_col):
    """Take i out of the list headed at ``heads[slot]`` (i must be in it).

    For a list whose head is in the cache.  The choices are bit masks, not
    conditional expressions: LLVM made ``heads[slot] = nx if pv < 0 else
    heads[slot]`` a store under a branch (storing back the value just read
    is a no-op to it), and the index choice below with it, mispredicted on
    ~0.4 of the calendar's unlinks at N = 3000 (``docs/developer/engine.md``).
    """
    nx = int64(pint[i, next_col])
    pv = int64(pint[i, prev_col])
    pv_none = pv >> 63  # all ones if pv < 0 (i heads the list), else 0
    nx_none = nx >> 63
    h = int64(heads[uint64(slot)])
    heads[uint64(slot)] = (nx & pv_none) | (h & ~pv_none)
    pint[uint64((i & pv_none) | (pv & ~pv_none)), next_col] = nx
    pint[uint64((i & nx_none) | (nx & ~nx_none)), prev_col] = pv


@jit(inline="always")
def unlink_cold(i, heads, slot, pint, next_col, prev_col):
    """:func:`unlink` for a list whose head is likely not in the cache (large N).

    Reads the head only if i heads the list: a branch the predictor may
    miss instead of a load that would miss the cache (the branch-free
    form lost 3 % at N = 10^6, where a collision partner's bucket is a
    random one).
    """
    nx = pint[i, next_col]
    pv = pint[i, prev_col]
    heads[uint64(slot)] = nx if pv < 0 else heads[uint64(slot)]
    pint[uint64(pv if pv >= 0 else i), next_col] = nx
    pint[uint64(nx if nx >= 0 else i), prev_col] = pv


@jit(inline="always")
def link(i, heads, slot, pint, next_col, prev_col):
    """Put i at the head of the list headed at ``heads[slot]`` (i must not be in a list)."""
    h = heads[uint64(slot)]
    pint[i, next_col] = h
    pint[uint64(h if h >= 0 else i), prev_col] = i  # an empty list: i's own link, reset next
    pint[i, prev_col] = -1
    heads[uint64(slot)] = i

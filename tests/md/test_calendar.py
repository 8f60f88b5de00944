import math

import numpy as np
import pytest

from drivengas.md._kernels.calendar import QKEY, QPREV, cq_fill, cq_top, cq_update
from drivengas.md._kernels.links import link, unlink, unlink_cold

NO_HORIZON = 2**62


def _queue(keys, n_buckets, inv_w, t=0.0):
    n = keys.shape[0]
    qhead = np.full(n_buckets, -1, dtype=np.int32)
    # the queue's columns of the engine's particle rows, the rest unused
    pint = np.zeros((n, QPREV + 1), dtype=np.int32)
    pf = np.zeros((n, QKEY + 1))
    qmeta = np.zeros(1, dtype=np.int64)
    cq_fill(t, keys, qhead, pint, pf, qmeta, inv_w, np.zeros(n, dtype=np.int32))
    return qhead, pint, pf, qmeta


@pytest.mark.parametrize("cold", [False, True])  # the two forms of the unlink
@pytest.mark.parametrize("year", [0.5, 4.0, 50.0])
def test_calendar_pops_in_time_order_under_random_updates(year, cold):
    # year = n_buckets / inv_w: short years put several years in one bucket
    # and leave whole years empty (the direct-search fallback), long ones
    # put many keys in each bin
    rng = np.random.default_rng(5)
    n, n_buckets = 300, 64
    inv_w = n_buckets / year
    ref = rng.exponential(size=n)
    ref[rng.random(n) < 0.1] = math.inf  # particles without an event
    qhead, pint, pf, qmeta = _queue(ref.copy(), n_buckets, inv_w)
    t = 0.0
    for step in range(4000):
        i, tev = cq_top(qhead, pint, pf, qmeta, inv_w, NO_HORIZON)
        assert tev == ref.min() and ref[i] == tev
        assert tev >= t  # never an event in the past
        t = tev
        # the popped particle gets a later event (now, soon or years ahead),
        # a random other one any future key, sometimes none
        ref[i] = t + rng.choice([0.0, rng.exponential(0.1), rng.exponential(3 * year)])
        cq_update(i, ref[i], qhead, pint, pf, inv_w, np.bool_(cold))
        j = rng.integers(n)
        ref[j] = math.inf if step % 7 == 0 else t + rng.exponential()
        cq_update(j, ref[j], qhead, pint, pf, inv_w, np.bool_(cold))
    np.testing.assert_array_equal(pf[:, QKEY], ref)


def test_calendar_stops_at_the_horizon_and_when_empty():
    n, n_buckets, inv_w = 50, 16, 10.0
    keys = np.linspace(1.0, 2.0, n)
    qhead, pint, pf, qmeta = _queue(keys, n_buckets, inv_w)
    # nothing before bin 5 (t < 0.6): the scan gives up at the horizon's bin
    assert cq_top(qhead, pint, pf, qmeta, inv_w, 5) == (-1, math.inf)
    assert cq_top(qhead, pint, pf, qmeta, inv_w, NO_HORIZON) == (0, 1.0)
    for i in range(n):
        cq_update(i, math.inf, qhead, pint, pf, inv_w, np.bool_(i % 2 == 0))
    assert np.all(qhead == -1)
    assert cq_top(qhead, pint, pf, qmeta, inv_w, NO_HORIZON) == (-1, math.inf)


@pytest.mark.parametrize("form", [unlink, unlink_cold])
def test_list_links_keep_every_list_as_a_reference_does(form):
    # random links and unlinks over a few lists, against Python lists: the
    # order of each list (new members at the head) and both link columns
    rng = np.random.default_rng(11)
    n, n_lists, nxt, prv = 40, 5, 0, 1
    heads = np.full(n_lists, -1, dtype=np.int32)
    pint = np.full((n, 2), -1, dtype=np.int32)
    ref = [[] for _ in range(n_lists)]
    where = {}
    for _ in range(3000):
        i = int(rng.integers(n))
        if i in where:
            form(np.int64(i), heads, np.int64(where[i]), pint, nxt, prv)
            ref[where.pop(i)].remove(i)
        else:
            slot = int(rng.integers(n_lists))
            link(np.int64(i), heads, np.int64(slot), pint, nxt, prv)
            ref[slot].insert(0, i)
            where[i] = slot
        for slot, members in enumerate(ref):
            walk, j = [], heads[slot]
            while j >= 0:
                walk.append(int(j))
                j = pint[j, nxt]
            assert walk == members
            for a, b in zip(members[:-1], members[1:], strict=True):
                assert pint[b, prv] == a
            if members:
                assert pint[members[0], prv] == -1

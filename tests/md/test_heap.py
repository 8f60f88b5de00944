import numpy as np

from drivengas.md._kernels.heap import heap_update, heapify


def test_heap_pops_in_time_order_under_random_updates():
    rng = np.random.default_rng(3)
    n = 257
    keys = rng.random(n)
    heap, hkey, hpos = np.zeros(n, np.int32), np.zeros(n), np.zeros(n, np.int32)
    heapify(keys.copy(), heap, hkey, hpos)
    ref = keys.copy()
    for _ in range(5000):
        i = heap[0]
        assert hkey[0] == ref.min() and ref[i] == ref.min()
        assert np.all(hpos[heap] == np.arange(n))
        # the top gets a later key, a random other particle any key
        ref[i] += rng.exponential()
        heap_update(i, ref[i], heap, hkey, hpos)
        j = rng.integers(n)
        ref[j] = ref.min() + rng.random()
        heap_update(j, ref[j], heap, hkey, hpos)
    np.testing.assert_array_equal(hkey, ref[heap])

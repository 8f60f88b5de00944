"""Do the engine's big arrays sit on huge pages, and does it matter?  One JSON line.

    PYTHONPATH=src python benchmarks/huge_pages.py [--case elastic_n1e6] [--arrays qhead,cell_head]
        [--slices 12] [--collisions 500000]

At N = 10^6 every event reads a few dozen scattered lines of ~240 MB of
arrays; on 4 kB pages each such read may also miss the TLB.  numpy asks
for transparent huge pages (``madvise``) on large allocations, but the
kernel grants them only for the 2 MB-aligned stretches of each mapping.
This script

1. builds the case twice and reports, for each array of the state, the
   fraction of its pages that are transparent huge pages
   (``/proc/self/pagemap`` and ``/proc/kpageflags``: needs root);
2. copies ``--arrays`` of the second simulation onto 2 MB-aligned,
   ``MADV_HUGEPAGE`` mappings (Linux), reports their fractions again, and
3. runs both in alternating slices (``engine.alternate``), printing the
   median ratio huge / plain with its quartiles.

Both simulations hold the same state, so they give the same bits; only the
memory they live in differs.
"""

from __future__ import annotations

import argparse
import json
import mmap
import struct
import sys

import numpy as np
from engine import alternate, build, ratio_quartiles, warm_up

PAGE = 4096
HUGE = 2 << 20
KPF_THP = 22  # bit of /proc/kpageflags: part of a transparent huge page
ARRAYS = ("pf", "pint", "qhead", "cell_head", "pid", "hkey")
_mappings: list[mmap.mmap] = []  # the huge-page copies' memory, kept alive


def thp_fraction(a: np.ndarray) -> float:
    """Fraction of the resident 4 kB pages of ``a`` that belong to transparent huge pages."""
    first = a.ctypes.data // PAGE
    count = (a.ctypes.data + a.nbytes - 1) // PAGE - first + 1
    resident = huge = 0
    with open("/proc/self/pagemap", "rb") as pagemap, open("/proc/kpageflags", "rb") as flags:
        pagemap.seek(first * 8)
        entries = struct.unpack(f"<{count}Q", pagemap.read(count * 8))
        for entry in entries:
            if not entry >> 63:  # not present
                continue
            resident += 1
            flags.seek((entry & ((1 << 55) - 1)) * 8)  # the page frame number
            huge += (struct.unpack("<Q", flags.read(8))[0] >> KPF_THP) & 1
    return round(huge / max(resident, 1), 3)


def huge_copy(a: np.ndarray) -> np.ndarray:
    """A copy of ``a`` on a 2 MB-aligned anonymous mapping advised for huge pages."""
    size = (a.nbytes // HUGE + 2) * HUGE
    mapping = mmap.mmap(-1, size, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    mapping.madvise(mmap.MADV_HUGEPAGE)  # before the first touch: faulted in as huge pages
    _mappings.append(mapping)
    raw = np.frombuffer(mapping, dtype=np.uint8)
    start = -raw.ctypes.data % HUGE
    out = raw[start : start + a.nbytes].view(a.dtype).reshape(a.shape)
    out[...] = a
    return out


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--case", default="elastic_n1e6")
    p.add_argument("--arrays", default="qhead,cell_head", help="state arrays to copy")
    p.add_argument("--slices", type=int, default=12)
    p.add_argument("--collisions", type=int, default=500_000, help="per slice and side")
    args = p.parse_args(argv)
    if not hasattr(mmap, "MADV_HUGEPAGE"):
        sys.exit("needs Linux (mmap.MADV_HUGEPAGE)")
    try:
        open("/proc/kpageflags", "rb").close()
    except OSError as err:
        sys.exit(f"cannot read /proc/kpageflags ({err.strerror}): run as root")
    names = args.arrays.split(",")
    unknown = [n for n in names if n not in ARRAYS]
    if unknown:  # before the set-up, which takes a minute at N = 10^6
        sys.exit(f"--arrays: {', '.join(unknown)} not among {', '.join(ARRAYS)}")
    sims = {"plain": build(args.case), "huge": build(args.case)}
    for sim in sims.values():
        warm_up(sim)
    plain = {n: thp_fraction(getattr(sims["plain"].state, n)) for n in ARRAYS}
    state = sims["huge"].state
    for n in names:
        setattr(state, n, huge_copy(getattr(state, n)))
    copied = {n: thp_fraction(getattr(state, n)) for n in names}
    rates = alternate(sims, dict.fromkeys(sims, args.collisions), args.slices)
    ratios = [h / q for h, q in zip(rates["huge"], rates["plain"], strict=True)]
    median, q1, q3 = ratio_quartiles(ratios)
    line = {
        "case": args.case,
        "thp_fraction_plain": plain,
        "thp_fraction_copied": copied,
        "ratio_huge_over_plain": median,
        "ratio_q1": q1,
        "ratio_q3": q3,
        "slices": args.slices,
    }
    print(json.dumps(line))


if __name__ == "__main__":
    main()

"""Where the compiled event loop spends its time: perf samples mapped onto its disassembly.

    PYTHONPATH=src python tools/perf/hotspots.py [--case elastic_n1e6] [--seconds 8]
        [--top 12] [--context 6] [--out DIR]

numba's compiled code has no symbols, so ``perf report`` shows bare
addresses.  This script runs one case of ``benchmarks/engine.py`` under
``perf record`` (software clock, so it works in VMs without hardware
counters).  At the end of the run the process writes its executable
anonymous mappings (numba's code) to files.  ``objdump`` disassembles
them, and each sample address is looked up in that listing.  It prints:

- the share of samples in numba code;
- the instructions with most samples, each with the ``--context``
  instructions before it.  A sample usually sits on the instruction after
  a load that missed the cache, so the load is just above it;
- the hottest 256-byte stretches of code.

Naming what a stretch does (bucket scan, neighbour scan, ...) is left to
the reader of the listing.  The instructions give it away: a ``vsqrtsd``
is a pair time, a ``vdivsd`` a crossing time, and a load at a row stride
of 64 bytes reads a particle row.  Needs ``perf`` and ``objdump`` on the
PATH.  The listing and the samples stay in ``--out``.
"""

from __future__ import annotations

import argparse
import collections
import ctypes
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parents[2] / "benchmarks"


def _run_case(case: str, seconds: float, out: Path) -> None:
    """The profiled process: the case as engine.py measures it, then its JIT code dumped."""
    sys.path.insert(0, str(BENCHMARKS))
    from engine import build, measure  # benchmarks/engine.py: the same case, warm-up and loop

    rate = measure(case, build(case), seconds)["collisions_per_cpu_second"]
    regions = []
    for line in Path("/proc/self/maps").read_text().splitlines():
        fields = line.split()
        # executable and anonymous (no backing file): code compiled in this process
        if fields[1].startswith("r-x") and len(fields) < 6:
            lo, hi = (int(x, 16) for x in fields[0].split("-"))
            path = out / f"code_{lo:x}.bin"
            path.write_bytes(ctypes.string_at(lo, hi - lo))
            regions.append({"start": lo, "end": hi, "file": path.name})
    (out / "regions.json").write_text(
        json.dumps({"case": case, "collisions_per_cpu_second": rate, "regions": regions})
    )


def _disassemble(out: Path, regions: list[dict]) -> dict[int, str]:
    listing: dict[int, str] = {}
    for r in regions:
        text = subprocess.run(
            ["objdump", "-D", "-b", "binary", "-m", "i386:x86-64",
             f"--adjust-vma={r['start']:#x}", str(out / r["file"])],
            capture_output=True, text=True, check=True,
        ).stdout  # fmt: skip
        for line in text.splitlines():
            # (objdump continues long encodings on a line without a mnemonic)
            m = re.match(r"\s+([0-9a-f]+):\s+(?:[0-9a-f]{2} )+\s*(\S.*)", line)
            if m:
                listing[int(m.group(1), 16)] = m.group(2).strip()
    return listing


def main(argv: list[str] | None = None) -> None:
    """Profile the case under perf, then print where its samples fall."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--case", default="elastic_n1e6", help="elastic_n<N> or reference_driven")
    p.add_argument("--seconds", type=float, default=8.0, help="CPU seconds profiled")
    p.add_argument("--top", type=int, default=12, help="hottest instructions shown")
    p.add_argument("--context", type=int, default=6, help="instructions shown before each")
    p.add_argument("--out", type=Path, default=Path("hotspots-output"))
    p.add_argument("--inner", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.inner:
        _run_case(args.case, args.seconds, args.out)
        return
    for tool in ("perf", "objdump"):
        if shutil.which(tool) is None:
            sys.exit(f"{tool} is not on the PATH (this script needs perf and objdump)")
    data = args.out / "perf.data"
    inner = [sys.executable, __file__, "--inner", "--case", args.case,
             "--seconds", str(args.seconds), "--out", str(args.out)]  # fmt: skip
    subprocess.run(
        ["perf", "record", "-F", "2000", "-e", "cpu-clock", "-o", str(data), "--", *inner],
        check=True, env={**os.environ, "OPENBLAS_NUM_THREADS": "1"},
    )  # fmt: skip
    info = json.loads((args.out / "regions.json").read_text())
    ips = subprocess.run(
        ["perf", "script", "-i", str(data), "-F", "ip"], capture_output=True, text=True, check=True
    ).stdout.split()
    samples = collections.Counter(int(x, 16) for x in ips)
    total = sum(samples.values())
    listing = _disassemble(args.out, info["regions"])
    addresses = sorted(listing)
    in_jit = {a: c for a, c in samples.items() if a in listing}
    jit_total = sum(in_jit.values())
    print(
        f"{info['case']}: {info['collisions_per_cpu_second'] / 1e6:.3f} M collisions / CPU-s; "
        f"{total} samples, {100 * jit_total / total:.1f} % in numba code "
        "(the rest: set-up, Python, the kernel)"
    )
    print(f"\nhottest instructions (share of all samples), with the {args.context} before each:")
    for a, c in sorted(in_jit.items(), key=lambda kv: -kv[1])[: args.top]:
        k = addresses.index(a)
        print(f"\n{100 * c / total:5.2f} %  {a:#x}")
        for b in addresses[max(k - args.context, 0) : k + 1]:
            mark = ">" if b == a else " "
            print(f"   {mark} {100 * samples.get(b, 0) / total:5.2f}  {b:#x}  {listing[b]}")
    stretches: collections.Counter[int] = collections.Counter()
    for a, c in in_jit.items():
        stretches[a // 256 * 256] += c
    print("\nhottest 256-byte stretches of code:")
    for a, c in stretches.most_common(args.top):
        kinds = sorted(
            {w for b in addresses if a <= b < a + 256 for w in ("vsqrtsd", "vdivsd")
             if listing[b].startswith(w)}
        )  # fmt: skip
        print(f"  {a:#x}  {100 * c / total:5.2f} %  {' '.join(kinds)}")


if __name__ == "__main__":
    main()

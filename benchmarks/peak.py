"""The machine's measured peaks (issue 19), the limits the other benchmarks' figures are read
against: add+max pairs per second in registers (float64 and float32, numba, all threads),
streaming add+max bandwidth, disk sequential write speed; plus the CPU model and flags.

Each is a plain numba loop or file write with no numpy or BLAS kernel in it, measured the way
``_common.measure_peaks`` measures it for the other benchmarks (best of several tries).

    python benchmarks/peak.py [--quick] [--json PATH] [--seed N]
"""

from __future__ import annotations

import sys
from typing import Any

from _common import (
    load_note,
    machine_info,
    measure_peaks,
    print_machine,
    print_peaks,
    standard_main,
)


def run(quick: bool, seed: int) -> dict[str, Any]:
    info = machine_info()
    print_machine(info)
    peaks = measure_peaks(("add_max64", "add_max32", "stream", "disk"), quick=quick)
    print_peaks(peaks)
    print(f"cpu flags: {' '.join(info.get('cpu_flags') or [])}")
    note = load_note(info["load_average_at_start"])
    print(note)
    return {"benchmark": "peak", "quick": quick, "seed": seed, "machine": info,
            "machine_peaks": peaks, "load_note": note}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    return standard_main(__doc__, run, argv)


if __name__ == "__main__":
    sys.exit(main())

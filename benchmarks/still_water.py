"""Freeze (or compare against) today's still-water results: the reference of "zero current
is bit-identical".

``--freeze PATH`` writes, with whatever code is on the path, the numbers that a current of
zero must reproduce bit for bit: the dynamics' numpy methods at seeded random states
(paper-uvms and ODIN), the three methods' plans of the ramped square with T1 + T5 failing
at 6 s, and two closed-loop rollouts (computed torque with the paper's noise and 10 % model
error; the saturation law, 3 s). ``tests/planner/test_currents_still_water.py`` recomputes them
with the present code, without a current and with ``current = [0, 0, 0]``, and compares
them exactly. The file in ``tests/data`` was written by the code before currents existed
(the integrated tree of issues 11-14 and 16-17 without the currents: i13 with the
chunked series evaluation, frozen when issue 15 was merged; first frozen at 0f22569)::

    python benchmarks/still_water.py --freeze tests/data/still_water_reference.npz

Without ``--freeze`` the script prints, as JSON, the largest difference of the present
code's numbers to the file (0.0 everywhere when bit-identical).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

# Run from anywhere: this folder's scripts must not shadow the packages.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
# What is frozen is declared beside the test that compares against it.
sys.path.insert(0, str(_HERE.parent / "tests" / "planner"))

from still_water_frozen import compute  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--freeze", type=Path, default=None, help="write the reference here")
    ap.add_argument(
        "--reference",
        type=Path,
        default=_HERE.parent / "tests" / "data" / "still_water_reference.npz",
        help="compare against this file (without --freeze)",
    )
    args = ap.parse_args()
    if args.freeze is not None:
        arrays = compute()
        args.freeze.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(args.freeze, **arrays)
        print(f"wrote {args.freeze} ({args.freeze.stat().st_size / 1024:.0f} KB)", file=sys.stderr)
        return
    with np.load(args.reference) as data:
        ref = {k: data[k] for k in data.files}
    report = {}
    for label, current in (("no current", None), ("current [0, 0, 0]", [0.0, 0.0, 0.0])):
        now = compute(current)
        report[label] = {k: float(np.max(np.abs(now[k] - ref[k]))) for k in ref}
    print(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()

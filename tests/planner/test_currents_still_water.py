"""Zero current is still water, bit for bit: the dynamics, the three methods' plans and two
closed-loop rollouts against numbers frozen by the code before currents existed.

``tests/data/still_water_reference.npz`` was written by ``benchmarks/still_water.py
--freeze`` with the code before this feature (the other issues' tree without the
currents, re-frozen when they were merged: the ODIN preset's buoyancy and the closed
forms' defaults changed with issue 13; the NLP's plan, by rounding (4e-11 N), when its
clearance rows moved to the body frame; first frozen at 0f22569); the present code
recomputes the same numbers without a current and with ``current = [0, 0, 0]``.

Against the file the comparison is to 1e-9 relative: its last digits are those of the
machine that wrote it (BLAS kernels and CPU; on an AMD EPYC with numpy 2.4.6 every array
differed from it by 1e-14 to 2e-12 relative, the NLP's plan included). On one machine the
zero current and no current are compared bit for bit when the code runs compiled (as the
file was written; the interpreted fallback rounds the two paths differently, then 1e-9).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import at_home_depth
from still_water_frozen import compute

import models
from planner.compiled import COMPILER
from problems.trajectory.compile import compiler_available

pytestmark = pytest.mark.slow  # builds, solves or serves: see the README's lanes

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data" / "still_water_reference.npz"
PAPER = models.load_robot("paper-uvms")


@pytest.fixture(scope="module")
def frozen():
    with np.load(DATA) as data:
        return {k: data[k] for k in data.files}


def _compare(
    now: dict, ref: dict, keys: list[str], exact: bool = False, from_file: bool = True
) -> None:
    ref = dict(ref)
    for k in keys:  # the file's coordinates were frozen from a home at the surface
        if k.endswith("/q") and from_file:
            ref[k] = at_home_depth(ref[k], PAPER)
    for k in keys:
        if exact:
            assert np.array_equal(now[k], ref[k]), (k, float(np.abs(now[k] - ref[k]).max()))
        else:
            scale = max(1.0, float(np.abs(ref[k]).max()))
            assert np.abs(now[k] - ref[k]).max() <= 1e-9 * scale, k


def test_no_current_is_todays_still_water(frozen):
    now = compute(None)
    assert set(now) == set(frozen)
    _compare(now, frozen, sorted(frozen))


def test_zero_current_is_still_water(frozen):
    """``environment.current = [0, 0, 0]`` for every method, ``current = [0, 0, 0]`` for
    the dynamics and ``simulate``: the same numbers as no current (bit for bit, compiled)
    and as the file."""
    zero = compute([0.0, 0.0, 0.0])
    _compare(zero, frozen, sorted(frozen))
    exact = compiler_available(COMPILER)
    _compare(zero, compute(None), sorted(frozen), exact=exact, from_file=False)

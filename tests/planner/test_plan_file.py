"""``Plan.load`` on corrupted files: only ``PlanFileError``, naming the file and the field.

A valid plan file is corrupted a few hundred ways (truncated, bit flips, wrong dtypes,
decreasing ``t``, NaN ``q``, huge header shapes, bad JSON metadata, odd zip members).
Each must either raise :class:`PlanFileError` whose message starts with the file name and
whose ``field`` is set, or load exactly the original plan (a flip in a byte that carries
no data, e.g. a zip timestamp: the CRC of every member guards the data).
"""

from __future__ import annotations

import io
import json
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from models.errors import PlanFileError
from planner.plan_result import PLAN_FORMAT, Plan

N, ND, P = 10, 9, 11  # nodes, coordinates, actuators of the synthetic plan


def _plan() -> Plan:
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, 1.0, N)
    return Plan(
        t=t,
        q=rng.normal(size=(N, ND)),
        w=rng.normal(size=(N, ND)),
        w_dot=rng.normal(size=(N, ND)),
        F=rng.normal(size=(N - 1, P)),
        ee=rng.normal(size=(N, 3)),
        ee_ref=rng.normal(size=(N, 3)),
        ee_raw=rng.normal(size=(N, 3)),
        method="pseudoinverse",
        robot_name="paper-uvms",
        task_name="square",
        options={"kp": 25.0},
        faults=((0, 6.0), ("T2", 1.5)),
        stats={"status": "ok"},
        metrics={"ee_error_max": 0.01},
    )


def _members(plan: Plan) -> dict[str, object]:
    arrays = {k: getattr(plan, k) for k in ("t", "q", "w", "w_dot", "F", "ee", "ee_ref")}
    return {**arrays, "ee_raw": plan.ee_raw, "meta": np.array(json.dumps(plan.meta()))}


def _npy(value: object) -> bytes:
    buf = io.BytesIO()
    np.save(buf, value, allow_pickle=True)  # object arrays too: the loader must refuse them
    return buf.getvalue()


def _zip(members: dict[str, bytes], compression: int = zipfile.ZIP_DEFLATED) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression) as zf:
        for name, data in members.items():
            zf.writestr(name, data)
    return buf.getvalue()


def _with(change: Callable[[dict], None]) -> bytes:
    """A plan file whose members (``{name: value}`` before .npy encoding) are changed."""
    members = _members(_plan())
    change(members)
    return _zip({f"{k}.npy": v if isinstance(v, bytes) else _npy(v) for k, v in members.items()})


def _meta(**changes: object) -> Callable[[dict], None]:
    def change(m: dict) -> None:
        meta = _plan().meta() | changes
        m["meta"] = np.array(json.dumps(meta))

    return change


def _set(name: str, value: object) -> Callable[[dict], None]:
    return lambda m: m.__setitem__(name, value)


def _huge_header() -> bytes:
    """A q.npy whose header claims 10^12 rows, followed by a few bytes."""
    header = "{'descr': '<f8', 'fortran_order': False, 'shape': (1000000000000, 9), }"
    header += " " * (118 - len(header)) + "\n"
    return b"\x93NUMPY\x01\x00" + len(header).to_bytes(2, "little") + header.encode() + b"\0" * 64


def _crafted() -> dict[str, bytes]:
    q = _plan().q
    t_down = _plan().t[::-1].copy()
    q_nan = q.copy()
    q_nan[3, 2] = np.nan
    return {
        "q int8": _with(_set("q", q.astype(np.int8))),
        "q complex": _with(_set("q", q.astype(np.complex128))),
        "q float32": _with(_set("q", q.astype(np.float32))),
        "q object": _with(_set("q", np.array([None, 1], dtype=object))),
        "q strings": _with(_set("q", np.array(["a", "b"]))),
        "q 3-D": _with(_set("q", q[None])),
        "q NaN": _with(_set("q", q_nan)),
        "F inf": _with(_set("F", np.full((N - 1, P), np.inf))),
        "F rows": _with(_set("F", np.zeros((N, P)))),
        "ee 2 columns": _with(_set("ee", np.zeros((N, 2)))),
        "t decreasing": _with(_set("t", t_down)),
        "t repeated": _with(_set("t", np.zeros(N))),
        "t scalar": _with(_set("t", np.array(1.0))),
        "q huge shape": _with(_set("q", _huge_header())),
        "q header garbage": _with(_set("q", b"\x93NUMPY\x01\x00\x10\x00{'descr': (((\n")),
        "q bad magic": _with(_set("q", b"NOT A NUMPY FILE")),
        "meta bad JSON": _with(_set("meta", np.array("{not json"))),
        "meta a list": _with(_set("meta", np.array("[]"))),
        "meta deep": _with(_set("meta", np.array("[" * 100_000 + "]" * 100_000))),
        "meta not a string": _with(_set("meta", np.arange(3.0))),
        "meta wrong format": _with(_meta(format="uvms-planner/plan/99")),
        "meta no format": _with(lambda m: m.__setitem__("meta", np.array("{}"))),
        "meta faults": _with(_meta(faults=[[0, "six"]])),
        "meta faults bool": _with(_meta(faults=[[True, 1.0]])),
        "meta options list": _with(_meta(options=[1, 2])),
        "meta method number": _with(_meta(method=3)),
        "no meta": _with(lambda m: m.pop("meta")),
        "no q": _with(lambda m: m.pop("q")),
        "extra member": _with(_set("evil", np.zeros(3))),
        "not a zip": b"this is not a zip archive at all",
        "empty": b"",
        "lzma": _zip({f"{k}.npy": _npy(v) for k, v in _members(_plan()).items()}, zipfile.ZIP_LZMA),
    }  # fmt: skip


def _corruptions(original: bytes) -> dict[str, bytes]:
    rng = np.random.default_rng(7)
    out = _crafted()
    for i, cut in enumerate(rng.integers(0, len(original), 80)):
        out[f"truncated {i} at {cut}"] = original[:cut]
    for i in range(480):
        data = bytearray(original)
        for pos in rng.integers(0, len(data), rng.integers(1, 4)):
            data[pos] ^= 1 << int(rng.integers(0, 8))
        out[f"bit flips {i}"] = bytes(data)
    return out


@pytest.mark.slow
def test_corrupted_plan_files_raise_only_plan_file_errors(tmp_path: Path) -> None:
    plan = _plan()
    path = tmp_path / "good.npz"
    plan.save(path)
    original = path.read_bytes()
    loaded = Plan.load(path)
    for key in ("t", "q", "w", "w_dot", "F", "ee", "ee_ref", "ee_raw"):
        np.testing.assert_array_equal(getattr(loaded, key), getattr(plan, key))
    assert loaded.faults == ((0, 6.0), ("T2", 1.5))
    cases = _corruptions(original)
    assert len(cases) > 500
    refused: dict[str, str] = {}
    for label, data in cases.items():
        bad = tmp_path / "bad.npz"
        bad.write_bytes(data)
        try:
            got = Plan.load(bad)
        except PlanFileError as exc:
            assert str(exc).startswith(f"{bad}: "), (label, exc)
            assert exc.field, (label, exc)
            refused[label] = exc.field
            continue
        for key in ("t", "q", "w", "w_dot", "F", "ee", "ee_ref"):  # loaded: the original
            np.testing.assert_array_equal(getattr(got, key), getattr(plan, key), err_msg=label)
    assert set(_crafted()) <= set(refused)  # every crafted corruption is refused
    assert sum(label.startswith("bit flips") for label in refused) > 300


@pytest.mark.parametrize(
    ("label", "field"),
    [
        ("q int8", "q"),
        ("q NaN", "q[3]"),
        ("t decreasing", "t[1]"),
        ("meta faults", "meta.faults[0]"),
    ],
)
def test_plan_file_errors_name_the_field(tmp_path: Path, label: str, field: str) -> None:
    bad = tmp_path / "bad.npz"
    bad.write_bytes(_crafted()[label])
    with pytest.raises(PlanFileError) as info:
        Plan.load(bad)
    assert info.value.field == field


def test_missing_and_unreadable_paths(tmp_path: Path) -> None:
    for path, field in ((tmp_path / "nope.npz", "path"), (tmp_path, "path")):
        with pytest.raises(PlanFileError) as info:
            Plan.load(path)
        assert info.value.field == field and str(path) in str(info.value)
    assert PLAN_FORMAT == "uvms-planner/plan/1"


def _bomb(path: Path, rows: int, compression: int = zipfile.ZIP_DEFLATED) -> None:
    """A valid plan file whose ``q.npy`` declares ``rows`` x 9 zeros (written in chunks,
    deflated: 1 GiB of them takes about 1 MB)."""
    members = {k: _npy(v) for k, v in _members(_plan()).items()}
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": (rows, ND)}
    )
    with zipfile.ZipFile(path, "w", compression) as zf:
        for name, data in members.items():
            if name != "q":
                zf.writestr(f"{name}.npy", data)
        with zf.open("q.npy", "w", force_zip64=True) as fh:
            fh.write(header.getvalue())
            chunk, left = bytes(1 << 22), rows * ND * 8
            while left:
                n = min(left, len(chunk))
                fh.write(chunk[:n])
                left -= n


@pytest.mark.slow
def test_a_zip_bomb_is_refused_at_its_header_without_inflating_it(tmp_path: Path) -> None:
    import tracemalloc

    path = tmp_path / "bomb.npz"
    _bomb(path, rows=((1 << 30) - 4096) // (ND * 8))  # ~1 GiB of zeros in ~1 MB
    assert path.stat().st_size < 2 << 20
    tracemalloc.start()
    try:
        with pytest.raises(PlanFileError, match="zip bomb") as info:
            Plan.load(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert info.value.field == "q"
    assert peak < 10 << 20  # it used to inflate all of it: 2.2 GB, 15 s


@pytest.mark.timing
def test_a_zip_bomb_is_refused_at_once(tmp_path: Path) -> None:
    import time

    path = tmp_path / "bomb.npz"
    _bomb(path, rows=(64 << 20) // (ND * 8))  # 64 MiB of zeros
    t0 = time.perf_counter()
    with pytest.raises(PlanFileError, match="zip bomb"):
        Plan.load(path)
    assert time.perf_counter() - t0 < 0.1


def test_shapes_are_checked_from_the_headers_before_any_data_are_read(tmp_path: Path) -> None:
    # q declares 1000 x the plan's nodes, stored uncompressed (no inflation to catch), and
    # its data are damaged past the header: the shape, not the data, is what is refused
    path = tmp_path / "rows.npz"
    _bomb(path, rows=1000 * N, compression=zipfile.ZIP_STORED)
    data = bytearray(path.read_bytes())
    at = data.index(b"'shape': (10000, 9)") + 500_000
    data[at : at + 16] = b"\xff" * 16  # breaks the member's CRC
    path.write_bytes(bytes(data))
    with pytest.raises(PlanFileError, match=r"shape \[10000, 9\]; expected \[10, 9\]") as info:
        Plan.load(path)
    assert info.value.field == "q"

"""Reading plan files defensively: every corruption is a :class:`PlanFileError`.

A plan file (:meth:`planner.Plan.save`) is a zip archive of ``.npy`` members: the float64
arrays ``t, q, w, w_dot, F, ee, ee_ref`` (and optionally ``ee_raw``) and a 0-d unicode
string ``meta`` holding JSON. :func:`read_plan_file` reads it without trusting it:

* only the expected members, stored or deflated, unencrypted, each at most
  :data:`MAX_MEMBER_BYTES` uncompressed;
* **headers first**: every member's ``.npy`` header is decompressed alone (a few hundred
  bytes) and checked before any member's data are: float64 arrays (no int8, complex or
  object arrays; nothing is unpickled), ``meta`` a unicode string; the shape the header
  declares must need exactly the member's declared size, the shapes must agree with each
  other (``q, w, w_dot`` (N+1, 6+n), ``F`` (N, p), ``ee, ee_ref`` (N+1, 3)), and a member
  that inflates more than :data:`MAX_INFLATION` times beyond :data:`INFLATION_FLOOR`
  bytes is refused (a zip bomb: plan data are float64 noise that deflate barely shrinks).
  A 1.05 MB file whose ``q.npy`` claims 1 GiB of zeros used to cost 15 s and 2.2 GB
  before its shape was refused; it is now refused at its header;
* the data are then read into an array of the declared size, never more;
* the arrays must be finite, with ``t`` strictly increasing; ``meta`` a JSON object of
  this format version with fields of the right types.

Whatever fails (truncation, bit flips, a wrong dtype, bad JSON) raises
:class:`~models.errors.PlanFileError` whose message starts with the file name and whose
``field`` names the member or metadata field (``"path"`` when the archive itself is
unreadable).
"""

from __future__ import annotations

import io
import json
import math
import os
import tokenize
import zipfile
import zlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from models.errors import PlanFileError

__all__ = [
    "ARRAYS",
    "INFLATION_FLOOR",
    "MAX_INFLATION",
    "MAX_MEMBER_BYTES",
    "OPTIONAL_ARRAYS",
    "PLAN_FORMAT",
    "read_plan_file",
]

PLAN_FORMAT = "uvms-planner/plan/1"
#: Arrays every plan file holds.
ARRAYS = ("t", "q", "w", "w_dot", "F", "ee", "ee_ref")
#: Arrays a plan file may hold.
OPTIONAL_ARRAYS = ("ee_raw",)
#: Largest uncompressed member [bytes] (1 GiB: 10^5 nodes x 64 columns is 51 MB).
MAX_MEMBER_BYTES = 1 << 30
#: Largest ratio of a member's uncompressed to compressed size. ``Plan.save`` deflates
#: float64 trajectories, whose mantissas barely compress (measured: ``q, w, w_dot, F``
#: 1.0-1.6, ``t`` 2-4, the task references up to 6, the JSON ``meta`` 6-8); a member of
#: exact zeros deflates ~1000x.
MAX_INFLATION = 64
#: Members up to this many bytes uncompressed are not held to :data:`MAX_INFLATION`
#: (16 MiB: 2e5 nodes of 9 coordinates; an all-zero ``w_dot`` of a short plan at rest
#: costs nothing to read).
INFLATION_FLOOR = 16 << 20
#: Largest ``.npy`` header [bytes] (numpy writes 128; version 2 allows 4 GiB of it).
_MAX_HEADER = 1 << 16

# What reading a corrupt archive or .npy header can raise (zipfile, zlib, numpy's header
# parser, which tokenises and literal_evals the header text).
_READ_ERRORS = (
    zipfile.BadZipFile,
    zlib.error,
    EOFError,
    OSError,
    ValueError,
    TypeError,
    KeyError,
    IndexError,
    SyntaxError,
    tokenize.TokenError,
    NotImplementedError,
    RuntimeError,
    RecursionError,
    MemoryError,
    OverflowError,
)
_HEADER_READERS = {
    (1, 0): np.lib.format.read_array_header_1_0,
    (2, 0): np.lib.format.read_array_header_2_0,
}


def _fail(path: str, field: str, message: str) -> PlanFileError:
    return PlanFileError(f"{path}: {field}: {message}", field=field)


@dataclass(frozen=True)
class _Header:
    """A member's ``.npy`` header, read before its data."""

    info: zipfile.ZipInfo
    shape: tuple[int, ...]
    fortran: bool
    dtype: np.dtype
    offset: int  # bytes of magic and header before the data


def _read_header(zf: zipfile.ZipFile, info: zipfile.ZipInfo, path: str, name: str) -> _Header:
    """The ``.npy`` header of one member (only its first bytes are decompressed), checked
    against the member's declared size."""
    if info.flag_bits & 0x1:
        raise _fail(path, name, "the member is encrypted")
    if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
        raise _fail(path, name, f"unsupported compression method {info.compress_type}")
    if info.file_size > MAX_MEMBER_BYTES:
        raise _fail(path, name, f"{info.file_size} bytes uncompressed; at most {MAX_MEMBER_BYTES}")
    ratio = info.file_size / max(1, info.compress_size)
    if info.file_size > INFLATION_FLOOR and ratio > MAX_INFLATION:
        raise _fail(
            path,
            name,
            f"{info.compress_size} bytes inflate to {info.file_size} ({ratio:.0f}x; at most "
            f"{MAX_INFLATION}x above {INFLATION_FLOOR} bytes): not a plan's data (a zip bomb?)",
        )
    try:
        with zf.open(info) as fh:
            head = fh.read(12)
            buf = io.BytesIO(head)
            version = np.lib.format.read_magic(buf)
            if version not in _HEADER_READERS:
                raise _fail(path, name, f"unsupported .npy format version {version}")
            size = int.from_bytes(head[8:10] if version == (1, 0) else head[8:12], "little")
            if size > _MAX_HEADER:
                raise _fail(path, name, f"a {size}-byte .npy header; at most {_MAX_HEADER}")
            prefix = 10 if version == (1, 0) else 12
            buf = io.BytesIO(head + fh.read(prefix + size - len(head)))
        np.lib.format.read_magic(buf)
        shape, fortran, dtype = _HEADER_READERS[version](buf)
    except PlanFileError:
        raise
    except _READ_ERRORS as exc:
        raise _fail(path, name, f"unreadable ({type(exc).__name__}: {str(exc)[:120]})") from None
    expected = "a 0-d unicode string" if name == "meta" else "float64"
    if (name == "meta") != (dtype.kind == "U") or (name != "meta" and dtype != np.float64):
        raise _fail(path, name, f"dtype {dtype.str!r}; {expected} required")
    offset = buf.tell()
    need = math.prod(shape) * dtype.itemsize
    if need != info.file_size - offset:
        raise _fail(
            path,
            name,
            f"header shape {list(shape)} needs {need} bytes of data; the member holds "
            f"{info.file_size - offset}",
        )
    return _Header(info, tuple(shape), bool(fortran), dtype, offset)


def _read_data(zf: zipfile.ZipFile, header: _Header, path: str, name: str) -> np.ndarray:
    """A member's data, read into an array of the size its checked header declares."""
    count = math.prod(header.shape)
    out = np.empty(count, dtype=header.dtype)
    view = memoryview(out.view(np.uint8))
    try:
        with zf.open(header.info) as fh:
            fh.read(header.offset)
            got = 0
            while got < len(view):
                n = fh.readinto(view[got:]) if hasattr(fh, "readinto") else 0
                if not n:
                    break
                got += n
            if got != len(view) or fh.read(1):
                raise _fail(path, name, f"{got} bytes of data; the header declares {len(view)}")
    except PlanFileError:
        raise
    except _READ_ERRORS as exc:
        raise _fail(path, name, f"unreadable ({type(exc).__name__}: {str(exc)[:120]})") from None
    arr = out.reshape(header.shape, order="F" if header.fortran else "C")
    return arr if name == "meta" else arr.astype(np.float64)  # native byte order


def _read_archive(path: str) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The arrays and the metadata: every header first, then the metadata (a file of
    another format says so before its shapes are judged), the shapes, the arrays."""
    try:
        zf = zipfile.ZipFile(path)
    except FileNotFoundError:
        raise PlanFileError(f"{path}: no such plan file", field="path") from None
    except _READ_ERRORS as exc:
        raise PlanFileError(
            f"{path}: not a readable plan file ({type(exc).__name__}: {str(exc)[:120]})",
            field="path",
        ) from None
    allowed = {*ARRAYS, *OPTIONAL_ARRAYS, "meta"}
    headers: dict[str, _Header] = {}
    with zf:
        for info in zf.infolist():
            name = info.filename.removesuffix(".npy")
            if name not in allowed or not info.filename.endswith(".npy"):
                raise _fail(
                    path, info.filename[:64], f"unexpected member; allowed: {sorted(allowed)}"
                )
            if name in headers:
                raise _fail(path, name, "the member appears twice")
            headers[name] = _read_header(zf, info, path, name)
        if "meta" not in headers:
            raise _fail(path, "meta", "no 'meta' entry: not a uvms-planner plan")
        meta = _read_meta(path, _read_data(zf, headers.pop("meta"), path, "meta"))
        _check_shapes(path, {k: h.shape for k, h in headers.items()})
        return {name: _read_data(zf, h, path, name) for name, h in headers.items()}, meta


def _check_shapes(path: str, shapes: dict[str, tuple[int, ...]]) -> None:
    """The arrays' shapes agree (from their headers, before any data are read)."""
    missing = [k for k in ARRAYS if k not in shapes]
    if missing:
        raise _fail(path, missing[0], f"missing arrays {missing}")
    t = shapes["t"]
    if len(t) != 1 or t[0] < 2:
        raise _fail(path, "t", f"must be 1-D with at least 2 nodes, got shape {list(t)}")
    n = t[0]
    nd = shapes["q"][1] if len(shapes["q"]) == 2 else -1
    p = shapes["F"][1] if len(shapes["F"]) == 2 else -1
    want = {"q": (n, nd), "w": (n, nd), "w_dot": (n, nd), "F": (n - 1, p)}
    want |= {k: (n, 3) for k in ("ee", "ee_ref", "ee_raw")}
    for key, expected in want.items():
        if key in shapes and (shapes[key] != expected or nd < 6 or p < 1):
            raise _fail(
                path,
                key,
                f"shape {list(shapes[key])}; expected {list(expected)} for {n} nodes (at "
                "least 6 coordinates and 1 actuator)",
            )


def _check_values(path: str, arrays: dict[str, np.ndarray]) -> None:
    """Finite arrays and a strictly increasing ``t``."""
    for key, arr in arrays.items():
        if key != "meta" and not np.all(np.isfinite(arr)):
            row = int(np.nonzero((~np.isfinite(arr.reshape(arr.shape[0], -1))).any(axis=1))[0][0])
            raise _fail(path, f"{key}[{row}]", "holds NaN or infinity")
    steps = np.diff(arrays["t"])
    if np.any(steps <= 0.0):
        k = int(np.nonzero(steps <= 0.0)[0][0])
        raise _fail(path, f"t[{k + 1}]", f"t must increase strictly (t[{k + 1}] <= t[{k}])")


_META_TYPES = {
    "method": str,
    "robot": str,
    "task": str,
    "options": dict,
    "stats": dict,
    "metrics": dict,
    "faults": list,
    "task_spec": dict,
}


def _read_meta(path: str, meta_array: np.ndarray) -> dict[str, Any]:
    if meta_array.shape != ():
        raise _fail(path, "meta", f"must be a 0-d string, got shape {list(meta_array.shape)}")
    try:
        meta = json.loads(str(meta_array.item()))
    except (ValueError, RecursionError) as exc:
        raise _fail(path, "meta", f"corrupt metadata ({type(exc).__name__})") from None
    if not isinstance(meta, dict):
        raise _fail(path, "meta", f"must be a JSON object, got {type(meta).__name__}")
    fmt = meta.get("format")
    if fmt != PLAN_FORMAT:
        raise _fail(
            path,
            "format",
            f"plan format {str(fmt)[:64]!r} is not supported (this version reads {PLAN_FORMAT!r})",
        )
    for key, kind in _META_TYPES.items():
        if key in meta and not isinstance(meta[key], kind):
            raise _fail(path, f"meta.{key}", f"must be a JSON {kind.__name__}")
    origin = meta.get("task_origin")
    if origin is not None and not (
        isinstance(origin, list)
        and len(origin) == 3
        and all(isinstance(x, int | float) and math.isfinite(x) for x in origin)
    ):
        raise _fail(path, "meta.task_origin", "must be [x, y, z] (finite numbers) or null")
    for i, fault in enumerate(meta.get("faults", [])):
        ok = isinstance(fault, list) and len(fault) == 2
        actuator, time = fault if ok else (None, None)
        ok = ok and isinstance(actuator, int | str) and not isinstance(actuator, bool)
        if not (ok and isinstance(time, int | float) and math.isfinite(time)):
            raise _fail(path, f"meta.faults[{i}]", "must be [actuator, time] (time finite)")
    return meta


def read_plan_file(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The arrays and the metadata of a plan file, all checked (see the module docstring).

    Raises
    ------
    PlanFileError
        The file is missing, corrupt, of another format version or inconsistent; the
        message names the file and ``field`` the member or metadata field.
    """
    text = os.fspath(path)
    members, meta = _read_archive(text)
    _check_values(text, members)
    return members, meta

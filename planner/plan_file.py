"""Reading plan files defensively: every corruption is a :class:`PlanFileError`.

A plan file (:meth:`planner.Plan.save`) is a zip archive of ``.npy`` members: the float64
arrays ``t, q, w, w_dot, F, ee, ee_ref`` (and optionally ``ee_raw``) and a 0-d unicode
string ``meta`` holding JSON. :func:`read_plan_file` reads it without trusting it:

* only the expected members, stored or deflated, unencrypted, each at most
  :data:`MAX_MEMBER_BYTES` uncompressed (a zip bomb or a header claiming a huge shape is
  refused before anything is allocated);
* each ``.npy`` header is parsed and checked against the member's size before the data
  are read; arrays must be float64 (no int8, complex or object arrays; nothing is
  unpickled), ``meta`` a unicode string;
* the arrays must be finite, of consistent shapes (``q, w, w_dot`` (N+1, 6+n), ``F``
  (N, p), ``ee, ee_ref`` (N+1, 3)), with ``t`` strictly increasing; ``meta`` a JSON
  object of this format version with fields of the right types.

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
from typing import Any

import numpy as np

from models.errors import PlanFileError

__all__ = ["ARRAYS", "MAX_MEMBER_BYTES", "OPTIONAL_ARRAYS", "PLAN_FORMAT", "read_plan_file"]

PLAN_FORMAT = "uvms-planner/plan/1"
#: Arrays every plan file holds.
ARRAYS = ("t", "q", "w", "w_dot", "F", "ee", "ee_ref")
#: Arrays a plan file may hold.
OPTIONAL_ARRAYS = ("ee_raw",)
#: Largest uncompressed member [bytes] (1 GiB: 10^5 nodes x 64 columns is 51 MB).
MAX_MEMBER_BYTES = 1 << 30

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


def _read_member(zf: zipfile.ZipFile, info: zipfile.ZipInfo, path: str, name: str) -> np.ndarray:
    """One ``.npy`` member, its header checked against its size before the data are read."""
    if info.flag_bits & 0x1:
        raise _fail(path, name, "the member is encrypted")
    if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
        raise _fail(path, name, f"unsupported compression method {info.compress_type}")
    if info.file_size > MAX_MEMBER_BYTES:
        raise _fail(path, name, f"{info.file_size} bytes uncompressed; at most {MAX_MEMBER_BYTES}")
    try:
        with zf.open(info) as fh:
            raw = fh.read(MAX_MEMBER_BYTES + 1)
        buf = io.BytesIO(raw)
        version = np.lib.format.read_magic(buf)
        if version not in _HEADER_READERS:
            raise _fail(path, name, f"unsupported .npy format version {version}")
        shape, fortran, dtype = _HEADER_READERS[version](buf)
    except PlanFileError:
        raise
    except _READ_ERRORS as exc:
        raise _fail(path, name, f"unreadable ({type(exc).__name__}: {str(exc)[:120]})") from None
    expected = "a 0-d unicode string" if name == "meta" else "float64"
    if (name == "meta") != (dtype.kind == "U") or (name != "meta" and dtype != np.float64):
        raise _fail(path, name, f"dtype {dtype.str!r}; {expected} required")
    count = math.prod(shape)
    offset = buf.tell()
    if count * dtype.itemsize != len(raw) - offset:
        raise _fail(
            path,
            name,
            f"header shape {list(shape)} needs {count * dtype.itemsize} bytes of data; the "
            f"member holds {len(raw) - offset}",
        )
    arr = np.frombuffer(raw, dtype=dtype, count=count, offset=offset)
    arr = arr.reshape(shape, order="F" if fortran else "C")
    return arr if name == "meta" else arr.astype(np.float64)  # native byte order, a copy


def _read_archive(path: str) -> dict[str, np.ndarray]:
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
    members: dict[str, np.ndarray] = {}
    with zf:
        for info in zf.infolist():
            name = info.filename.removesuffix(".npy")
            if name not in allowed or not info.filename.endswith(".npy"):
                raise _fail(
                    path, info.filename[:64], f"unexpected member; allowed: {sorted(allowed)}"
                )
            if name in members:
                raise _fail(path, name, "the member appears twice")
            members[name] = _read_member(zf, info, path, name)
    if "meta" not in members:
        raise _fail(path, "meta", "no 'meta' entry: not a uvms-planner plan")
    return members


def _check_arrays(path: str, arrays: dict[str, np.ndarray]) -> None:
    missing = [k for k in ARRAYS if k not in arrays]
    if missing:
        raise _fail(path, missing[0], f"missing arrays {missing}")
    t = arrays["t"]
    if t.ndim != 1 or t.size < 2:
        raise _fail(path, "t", f"must be 1-D with at least 2 nodes, got shape {list(t.shape)}")
    n = t.size
    nd = arrays["q"].shape[1] if arrays["q"].ndim == 2 else -1
    p = arrays["F"].shape[1] if arrays["F"].ndim == 2 else -1
    shapes = {"q": (n, nd), "w": (n, nd), "w_dot": (n, nd), "F": (n - 1, p)}
    shapes |= {k: (n, 3) for k in ("ee", "ee_ref", "ee_raw")}
    for key, want in shapes.items():
        if key in arrays and (arrays[key].shape != want or nd < 6 or p < 1):
            raise _fail(
                path,
                key,
                f"shape {list(arrays[key].shape)}; expected {list(want)} for {n} nodes (at "
                "least 6 coordinates and 1 actuator)",
            )
    for key, arr in arrays.items():
        if key != "meta" and not np.all(np.isfinite(arr)):
            row = int(np.nonzero((~np.isfinite(arr.reshape(arr.shape[0], -1))).any(axis=1))[0][0])
            raise _fail(path, f"{key}[{row}]", "holds NaN or infinity")
    steps = np.diff(t)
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
    members = _read_archive(text)
    meta = _read_meta(text, members.pop("meta"))
    _check_arrays(text, members)
    return members, meta

"""Numeric arrays in requests and replies: the compact base64 form and nested lists.

An array travels as ``{"dtype": "float64", "shape": [rows, cols], "data": "<base64>"}``:
the little-endian IEEE-754 float64 values in C (row-major) order. Requests may give
small arrays as plain nested JSON lists instead. Python callers may pass numpy arrays.

:func:`vector` and :func:`matrix` make the annotated field types the request models use:
they decode either form into a new, writable, native-endian ``float64`` numpy array,
check sizes before decoding, refuse NaN/Inf, serialise back to the compact form, and
describe themselves in JSON Schema by reference to :data:`ARRAY_DEFS`.
"""

from __future__ import annotations

import base64
import binascii
import itertools
from typing import Annotated, Any

import numpy as np
from pydantic import PlainSerializer, PlainValidator, WithJsonSchema

from models.declared import HERE, custom_error, fmt, full_match
from models.errors import InvalidRequestError

__all__ = [
    "ARRAY_DEFS",
    "REF",
    "Bounds",
    "decode_array",
    "encode_array",
    "matrix",
    "resolve_refs",
    "vector",
]

#: Key of a placeholder ``{REF: "compact_array"}`` in hand-written field schemas; pydantic
#: checks the ``$ref`` it writes itself, so shared definitions are referenced this way and
#: :func:`resolve_refs` turns the placeholders into ``{"$ref": "#/$defs/<name>"}``.
REF = "x-uvms-ref"

#: JSON Schema definitions the array fields refer to (``#/$defs/...``).
ARRAY_DEFS: dict[str, Any] = {
    "compact_array": {
        "type": "object",
        "description": "Compact array: little-endian IEEE-754 float64 values in C "
        "(row-major) order, base64 encoded.",
        "required": ["dtype", "shape", "data"],
        "additionalProperties": False,
        "properties": {
            "dtype": {"enum": ["float64", "<f8"]},
            "shape": {
                "type": "array",
                "items": {"type": "integer", "minimum": 0},
                "minItems": 1,
                "maxItems": 2,
            },
            "data": {
                "type": "string",
                "contentEncoding": "base64",
                "pattern": full_match("[A-Za-z0-9+/]*={0,2}"),
            },
        },
    },
}


def resolve_refs(node: Any) -> Any:
    """A copy of a JSON Schema with every ``{REF: name}`` placeholder as a ``$ref``."""
    if isinstance(node, dict):
        out = {k: resolve_refs(v) for k, v in node.items() if k != REF}
        if REF in node:
            out["$ref"] = f"#/$defs/{node[REF]}"
        return out
    if isinstance(node, list):
        return [resolve_refs(v) for v in node]
    return node


def encode_array(a: Any) -> dict[str, Any]:
    """Compact array form ``{"dtype": "float64", "shape": [...], "data": base64}``.

    The data are the little-endian float64 values in C (row-major) order.
    """
    arr = np.ascontiguousarray(np.asarray(a, dtype="<f8"))
    return {
        "dtype": "float64",
        "shape": list(arr.shape),
        "data": base64.b64encode(arr.tobytes()).decode("ascii"),
    }


def _bad(message: str, field: str) -> InvalidRequestError:
    return InvalidRequestError(message, field=field)


#: The Python types a JSON number decodes to (not bool, although it is an int).
_NUMBERS = frozenset({int, float})


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool)


def _decode_compact(
    obj: dict[str, Any], field: str, *, ndim: int, max_rows: int, max_cols: int
) -> np.ndarray:
    unknown = sorted(set(obj) - {"dtype", "shape", "data"})
    if unknown:
        raise _bad(
            f"unknown key {unknown[0][:64]!r} in {field}; allowed: ['data', 'dtype', 'shape']",
            f"{field}.{unknown[0][:64]}",
        )
    for key in ("dtype", "shape", "data"):
        if key not in obj:
            raise _bad(f"missing required key {key!r} in {field}", f"{field}.{key}")
    if obj["dtype"] not in ("float64", "<f8"):
        raise _bad(f"{field}.dtype is {str(obj['dtype'])[:32]!r}; only 'float64' allowed", field)
    shape = obj["shape"]
    if not isinstance(shape, list) or len(shape) != ndim:
        raise _bad(f"{field}.shape must be a list of {ndim} integers", f"{field}.shape")
    for s in shape:
        if not isinstance(s, int) or isinstance(s, bool) or s < 0:
            raise _bad(f"{field}.shape must hold non-negative integers", f"{field}.shape")
    if shape[0] > max_rows:
        raise _bad(f"{field} has {shape[0]} rows; at most {max_rows} allowed", f"{field}.shape")
    if ndim == 2 and shape[1] > max_cols:
        raise _bad(f"{field} has {shape[1]} columns; at most {max_cols} allowed", f"{field}.shape")
    data = obj["data"]
    if not isinstance(data, str):
        raise _bad(f"{field}.data must be a base64 string", f"{field}.data")
    n = int(np.prod(shape))
    if len(data) != 4 * ((8 * n + 2) // 3):
        raise _bad(
            f"{field}.data has {len(data)} base64 characters; shape {shape} needs "
            f"{4 * ((8 * n + 2) // 3)}",
            f"{field}.data",
        )
    try:
        raw = base64.b64decode(data, validate=True)
    except (binascii.Error, ValueError):
        raise _bad(f"{field}.data is not valid base64", f"{field}.data") from None
    if len(raw) != 8 * n:
        raise _bad(f"{field}.data holds {len(raw)} bytes; shape {shape} needs {8 * n}", field)
    return np.frombuffer(raw, dtype="<f8").astype(np.float64).reshape(shape)


def _decode_nested(
    obj: list[Any], field: str, *, ndim: int, max_rows: int, max_cols: int
) -> np.ndarray:
    if len(obj) > max_rows:
        raise _bad(f"{field} has {len(obj)} rows; at most {max_rows} allowed", field)
    if ndim == 1:
        if not _NUMBERS.issuperset(map(type, obj)):  # one C-level pass; bool is not a number
            i = next(i for i, x in enumerate(obj) if not _is_number(x))
            raise _bad(
                f"{field} must be a list of numbers ({field}[{i}] is a {type(obj[i]).__name__})",
                field,
            )
        return np.array(obj, dtype=np.float64).reshape(len(obj))
    width = len(obj[0]) if obj and isinstance(obj[0], list) else 0
    if width > max_cols:
        raise _bad(f"{field} has {width} columns; at most {max_cols} allowed", field)
    fast = (
        set(map(type, obj)) <= {list}
        and set(map(len, obj)) <= {width}
        and _NUMBERS.issuperset(map(type, itertools.chain.from_iterable(obj)))
    )
    if not fast:  # find the first bad row, for the message
        for i, row in enumerate(obj):
            if not isinstance(row, list) or len(row) != width:
                raise _bad(f"{field}[{i}] must be a list of {width} numbers", f"{field}[{i}]")
            if not all(_is_number(x) for x in row):
                raise _bad(f"{field}[{i}] must be a list of numbers", f"{field}[{i}]")
    return np.array(obj, dtype=np.float64).reshape(len(obj), width)


def _from_numpy(obj: Any, field: str, *, ndim: int, max_rows: int, max_cols: int) -> np.ndarray:
    try:
        arr = np.array(obj, dtype=np.float64)
    except (TypeError, ValueError):
        raise _bad(f"{field} must be an array of numbers", field) from None
    if arr.ndim != ndim:
        raise _bad(f"{field} must have {ndim} dimension(s), got shape {list(arr.shape)}", field)
    if arr.shape[0] > max_rows:
        raise _bad(f"{field} has {arr.shape[0]} rows; at most {max_rows} allowed", field)
    if ndim == 2 and arr.shape[1] > max_cols:
        raise _bad(f"{field} has {arr.shape[1]} columns; at most {max_cols} allowed", field)
    return arr


def decode_array(
    obj: Any,
    field: str,
    *,
    ndim: int,
    max_rows: int,
    cols: int | None = None,
    max_cols: int = 64,
    finite: bool = True,
) -> np.ndarray:
    """Decode an array given compactly (:func:`encode_array`), as nested lists or numpy.

    Parameters
    ----------
    obj
        The value.
    field
        Field name for error messages.
    ndim
        Required number of dimensions (1 or 2).
    max_rows
        Largest length along axis 0 (checked before any data is decoded).
    cols
        Required length along axis 1 (``ndim == 2``), or None for any up to ``max_cols``.
    max_cols
        Largest length along axis 1.
    finite
        Refuse NaN/Inf values.

    Returns
    -------
    numpy.ndarray
        A new, writable, native-endian float64 array.

    Raises
    ------
    InvalidRequestError
        Wrong form, shape, size or values.
    """
    if isinstance(obj, dict):
        arr = _decode_compact(obj, field, ndim=ndim, max_rows=max_rows, max_cols=max_cols)
    elif isinstance(obj, list):
        arr = _decode_nested(obj, field, ndim=ndim, max_rows=max_rows, max_cols=max_cols)
    elif isinstance(obj, np.ndarray | tuple):
        arr = _from_numpy(obj, field, ndim=ndim, max_rows=max_rows, max_cols=max_cols)
    else:
        raise _bad(
            f"{field} must be an array (nested list or {{dtype, shape, data}}), "
            f"got {type(obj).__name__}",
            field,
        )
    if ndim == 2 and cols is not None and arr.shape[1] != cols:
        raise _bad(f"{field} has {arr.shape[1]} columns; {cols} required", field)
    if finite and arr.size and not np.all(np.isfinite(arr)):
        row = int(np.nonzero((~np.isfinite(arr.reshape(arr.shape[0], -1))).any(axis=1))[0][0])
        where = f"{field}[{row}]"
        value = arr[row].tolist() if arr.ndim == 2 else fmt(float(arr[row]))
        raise _bad(f"{where} = {value} is not finite; finite values required", where)
    return arr


#: Ranges of an array's entries: ``((limit, unit), ...)``; entry (or column) ``i`` must
#: satisfy ``|x| <= limit_i``, the last pair applying to every later entry. Empty: any
#: finite value.
Bounds = tuple[tuple[float, str], ...]


def _limits_of(bounds: Bounds, n: int) -> np.ndarray:
    limits = np.full(n, np.inf)
    for i in range(n):
        limits[i] = bounds[min(i, len(bounds) - 1)][0]
    return limits


def _check_bounds(arr: np.ndarray, bounds: Bounds) -> None:
    """Raise naming the first entry of ``arr`` outside ``bounds`` (along the last axis)."""
    if not bounds or not arr.size:
        return
    cols = arr.shape[-1]
    over = np.abs(arr) > _limits_of(bounds, cols)
    if not over.any():
        return
    flat = int(np.flatnonzero(over)[0])
    index = np.unravel_index(flat, arr.shape)
    limit, unit = bounds[min(int(index[-1]), len(bounds) - 1)]
    where = HERE + "".join(f"[{int(i)}]" for i in index)
    raise custom_error(
        f"{where} = {fmt(float(arr[index]))} {unit} is out of range; allowed "
        f"[{fmt(-limit)}, {fmt(limit)}] {unit}",
        sub=where[len(HERE) :],
    )


def _items_schema(bounds: Bounds) -> dict[str, Any]:
    """``items`` / ``prefixItems`` of a nested list whose entries obey ``bounds``."""
    if not bounds:
        return {"items": {"type": "number"}}

    def number(limit: float) -> dict[str, Any]:
        return {"type": "number", "minimum": -limit, "maximum": limit}

    out: dict[str, Any] = {"items": number(bounds[-1][0])}
    if len(bounds) > 1:
        out["prefixItems"] = [number(limit) for limit, _ in bounds[:-1]]
    return out


def _validator(
    ndim: int, max_rows: int, cols: int | None, max_cols: int, min_rows: int, bounds: Bounds
):
    def validate(value: Any) -> np.ndarray:
        try:
            arr = decode_array(
                value, HERE, ndim=ndim, max_rows=max_rows, cols=cols, max_cols=max_cols
            )
        except InvalidRequestError as exc:
            raise custom_error(exc.message, sub=(exc.field or HERE)[len(HERE) :]) from None
        if arr.shape[0] < min_rows:
            raise custom_error(f"{HERE} needs at least {min_rows} rows, got {arr.shape[0]}")
        _check_bounds(arr, bounds)
        return arr

    return validate


def _serialise(a: np.ndarray, info: Any) -> Any:
    return encode_array(a) if info.mode == "json" else a


def vector(max_rows: int, min_rows: int = 0, description: str = "", bounds: Bounds = ()) -> Any:
    """Field type of a 1-D float64 array of at most ``max_rows`` values (within
    ``bounds``, see :data:`Bounds`)."""
    nested = {"type": "array", **_items_schema(bounds), "maxItems": max_rows}
    if min_rows:
        nested["minItems"] = min_rows
    schema: dict[str, Any] = {"oneOf": [nested, {REF: "compact_array"}]}
    if description:
        schema["description"] = description
    return Annotated[
        np.ndarray,
        PlainValidator(_validator(1, max_rows, None, 1, min_rows, bounds)),
        PlainSerializer(_serialise),
        WithJsonSchema(schema),
    ]


def matrix(
    max_rows: int,
    cols: int | None = None,
    max_cols: int = 64,
    description: str = "",
    bounds: Bounds = (),
) -> Any:
    """Field type of a 2-D float64 array (rows along axis 0, ``cols`` columns if given;
    column ``j`` within ``bounds``, see :data:`Bounds`)."""
    row: dict[str, Any] = {"type": "array", **_items_schema(bounds)}
    if cols is not None:
        row.update(minItems=cols, maxItems=cols)
    else:
        row["maxItems"] = max_cols
    nested = {"type": "array", "items": row, "maxItems": max_rows}
    schema: dict[str, Any] = {"oneOf": [nested, {REF: "compact_array"}]}
    if description:
        schema["description"] = description
    return Annotated[
        np.ndarray,
        PlainValidator(_validator(2, max_rows, cols, max_cols, 0, bounds)),
        PlainSerializer(_serialise),
        WithJsonSchema(schema),
    ]

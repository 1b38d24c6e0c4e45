"""The one JSON encoder of the project, with its one convention for non-finite numbers.

Every JSON text the project writes (service replies and requests, plan files' metadata,
batch summaries, comparison reports, the CLI's ``--json`` files) is written by
:func:`dumps`; cache keys are made by :func:`canonical`.

Conventions
-----------
* **Strict JSON.** JSON has no NaN or infinity literal, so non-finite numbers travel as
  the strings ``"NaN"``, ``"Infinity"``, ``"-Infinity"`` (what Python's ``float()``
  and JavaScript's ``Number()`` parse back). :func:`from_json` (and :func:`loads`) turn
  those three strings back into floats; a reader that knows which fields hold numbers
  (``metrics``, ``stats``, ``options``) applies it there.
* **Plain values.** numpy scalars become Python numbers and bools, arrays nested lists,
  tuples lists, mapping keys strings (:func:`plain`, which keeps non-finite floats as
  floats: it makes Python values JSON-shaped, it does not write JSON). Any other object
  is written as its ``str`` (a TOML date, a path).
* **UTF-8.** Text is not ASCII-escaped; bodies on the wire are its UTF-8 bytes.

>>> dumps({"peak": float("inf"), "ok": True})
'{"peak":"Infinity","ok":true}'
>>> from_json({"peak": "Infinity"})
{'peak': inf}
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["NONFINITE", "canonical", "dumps", "from_json", "loads", "plain", "to_json"]

#: The spelling of each non-finite number in JSON text, and back.
NONFINITE: Mapping[str, float] = {"NaN": math.nan, "Infinity": math.inf, "-Infinity": -math.inf}


def _nonfinite(x: float) -> str:
    return "NaN" if math.isnan(x) else ("Infinity" if x > 0 else "-Infinity")


def _convert(value: Any, strings: bool) -> Any:
    if value is None or isinstance(value, bool | str):
        return value
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if isinstance(value, float | np.floating):
        x = float(value)
        return _nonfinite(x) if strings and not math.isfinite(x) else x
    if isinstance(value, np.ndarray):
        return _convert(value.tolist(), strings)
    if isinstance(value, Mapping):
        return {str(k): _convert(v, strings) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_convert(v, strings) for v in value]
    return str(value) if strings else value


def plain(value: Any) -> Any:
    """``value`` with numpy scalars and arrays as Python numbers and lists, tuples as
    lists and mapping keys as strings; floats (non-finite ones too) and other objects
    are kept. For results that must be JSON-shaped in Python (a plan's ``stats``)."""
    return _convert(value, strings=False)


def to_json(value: Any) -> Any:
    """:func:`plain` with non-finite floats as ``"NaN"``, ``"Infinity"``, ``"-Infinity"``
    and any other object as its ``str``: what :func:`dumps` writes."""
    return _convert(value, strings=True)


def from_json(value: Any) -> Any:
    """The inverse of :func:`to_json` for numbers: the strings ``"NaN"``, ``"Infinity"``,
    ``"-Infinity"`` anywhere in a nested structure become floats again."""
    if isinstance(value, str):
        return NONFINITE.get(value, value)
    if isinstance(value, dict):
        return {k: from_json(v) for k, v in value.items()}
    if isinstance(value, list):
        return [from_json(v) for v in value]
    return value


def dumps(value: Any, *, indent: int | None = None, sort_keys: bool = False) -> str:
    """Strict JSON text of ``value`` (:func:`to_json` first): compact without ``indent``.

    Raises
    ------
    ValueError
        Only for a structure that refers to itself.
    """
    separators = (",", ":") if indent is None else (",", ": ")
    return json.dumps(
        to_json(value),
        allow_nan=False,
        ensure_ascii=False,
        indent=indent,
        separators=separators,
        sort_keys=sort_keys,
    )


def loads(text: str | bytes) -> Any:
    """Parse JSON text written by :func:`dumps` (or by earlier versions, whose plan files
    may hold bare ``NaN`` literals) and apply :func:`from_json` everywhere.

    Raises
    ------
    json.JSONDecodeError
        Not JSON.
    """
    return from_json(json.loads(text))


def canonical(value: Any) -> str:
    """A stable text of ``value`` for hashing (cache keys, job ids): sorted keys, no
    spaces, unknown objects by their ``str``, floats by ``repr`` (a NaN as ``NaN``). It
    is never parsed, so it keeps the exact bytes of the keys already on disk; it is not
    a data encoding (write data with :func:`dumps`)."""
    return json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)

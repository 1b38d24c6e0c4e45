"""What an error reply may say: request paths and short numbers, nothing internal.

Error messages come from every layer. The request models (:mod:`models.declared`) name
request paths and print numbers to 4 significant digits, but an error raised further
down (an allocation weight, a spline coefficient) names its own argument and may print
a numpy array or a 300-digit number. :func:`public_error` is applied to every error reply
(:meth:`service.processor.Outcome.error`):

* ``field`` is kept when it is a request path, i.e. when the error was raised while the
  request was decoded (the declared models name the offending value's path, unknown keys
  included), or when its first part is a field of the request (``task.waypoints.p[1]``,
  ``options.kp``); otherwise it is dropped (``null``);
* numbers with more than 4 significant digits get 4 (``1.062``, ``1e+301``); integers
  below 10^6 stay as they are (the rule of :func:`models.declared.fmt`);
* numpy array and scalar reprs become short lists and plain numbers
  (``[1.062, inf, 1, ...] (11 values)``);
* the message is cut at :data:`MAX_MESSAGE_CHARS` characters.
"""

from __future__ import annotations

import re

from models.declared import fmt
from planner.requests import CheckRequest, PlanRequest

__all__ = ["MAX_MESSAGE_CHARS", "REQUEST_FIELDS", "public_error", "public_message"]

#: Longest message sent [characters].
MAX_MESSAGE_CHARS = 1000
#: Top-level fields of the requests (wire names): a kept ``field`` starts with one of them.
REQUEST_FIELDS = frozenset(
    f.alias or name
    for model in (PlanRequest, CheckRequest)
    for name, f in model.model_fields.items()
)
_ARRAY_SHOWN = 6

# A number standing alone: not part of a name (T2, plan-request/1) or an index (t[3]).
_NUMBER = re.compile(r"(?<![\w.\[/-])-?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?(?![\w\]]|\.\d)")
_ARRAY = re.compile(r"array\(\s*(\[[^()]*?\])\s*(?:,\s*dtype=[\w.]+)?\s*\)", re.DOTALL)
_NP_SCALAR = re.compile(r"np\.\w+\(\s*([^()]*?)\s*\)")
_ELEMENT = re.compile(r"-?(?:inf|nan|(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)")
_HEAD = re.compile(r"[^.\[]+")


def _short_number(match: re.Match[str]) -> str:
    text = match.group(0)
    value = float(text)
    if re.fullmatch(r"-?\d+", text):
        return text if abs(value) < 10**6 else fmt(value)
    digits = re.sub(r"[eE].*", "", text).lstrip("-").replace(".", "").lstrip("0")
    return fmt(value) if len(digits) > 4 else text


def _short_array(match: re.Match[str]) -> str:
    values = _ELEMENT.findall(match.group(1))
    shown = ", ".join(_NUMBER.sub(_short_number, v) for v in values[:_ARRAY_SHOWN])
    if len(values) > _ARRAY_SHOWN:
        return f"[{shown}, ...] ({len(values)} values)"
    return f"[{shown}]"


def public_message(message: str) -> str:
    """``message`` with short numbers and arrays (see the module notes)."""
    text = _ARRAY.sub(_short_array, message)
    text = _NP_SCALAR.sub(lambda m: m.group(1), text)
    text = _NUMBER.sub(_short_number, text)
    if len(text) > MAX_MESSAGE_CHARS:
        text = text[: MAX_MESSAGE_CHARS - 3] + "..."
    return text


def public_error(
    message: str, field: str | None, *, decoding: bool = False
) -> tuple[str, str | None]:
    """``(message, field)`` as an error reply may carry them.

    Parameters
    ----------
    message, field
        The exception's message and field.
    decoding
        The error was raised while the request was decoded (its field is a request path
        by construction, unknown top-level keys included).
    """
    if field is not None and not decoding:
        head = _HEAD.match(field)
        if head is None or head.group(0) not in REQUEST_FIELDS:
            field = None
    return public_message(message), field

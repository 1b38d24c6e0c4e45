"""What every reply model shares: the :class:`Reply` base and the field types of replies.

A reply is encoded from its model (:meth:`Reply.as_json`, then :func:`models.json_codec.dumps`)
and decoded into it (:meth:`Reply.decode`), so a reply on the wire is always what its
model (and so its JSON Schema file) says:

* arrays (:func:`array`) travel compact (``#/$defs/compact_array``: little-endian
  float64, C order, base64) and decode to float64 numpy arrays;
* numbers that may be non-finite (:data:`XFloat`) and the free-form objects
  (:data:`JSONObject`: metrics, stats, options) follow the one convention of
  :mod:`models.json_codec`: ``"NaN"``, ``"Infinity"``, ``"-Infinity"`` on the wire, floats
  in Python (``#/$defs/xnumber``).
"""

from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal, TypeVar

from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PlainSerializer,
    PlainValidator,
    ValidationError,
    WithJsonSchema,
)

from models import json_codec
from models.errors import InvalidRequestError
from planner.requests.arrays import REF, decode_array, encode_array
from service.errors import ServiceError

__all__ = [
    "XNUMBER",
    "JSONObject",
    "Reply",
    "Seconds",
    "Timing",
    "XFloat",
    "array",
    "schema_const",
]

R = TypeVar("R", bound="Reply")

#: JSON Schema of a number that may be non-finite (``#/$defs/xnumber``).
XNUMBER: dict[str, Any] = {
    "oneOf": [{"type": "number"}, {"enum": list(json_codec.NONFINITE)}],
    "description": "A number; non-finite values as the strings NaN, Infinity, -Infinity.",
}

#: Largest array a reply decodes (client side: the service is trusted for sizes).
_HUGE = 1 << 40


def array(ndim: int, description: str, *, cols: int | None = None) -> Any:
    """Field type of a compact array of ``ndim`` dimensions (non-finite values allowed)."""

    def decode(value: Any) -> Any:
        try:
            return decode_array(
                value, "array", ndim=ndim, max_rows=_HUGE, cols=cols, max_cols=1 << 20, finite=False
            )
        except InvalidRequestError as exc:  # a malformed reply: reported by Reply.decode
            raise ValueError(exc.message) from None

    return Annotated[
        Any,
        PlainValidator(decode),
        PlainSerializer(encode_array, when_used="json"),
        WithJsonSchema({REF: "compact_array", "description": description}),
    ]


def _xfloat(value: Any) -> Any:
    return json_codec.NONFINITE.get(value, value) if isinstance(value, str) else value


#: A number that may be non-finite: ``"Infinity"`` on the wire, ``inf`` in Python.
XFloat = Annotated[
    float,
    BeforeValidator(_xfloat),
    PlainSerializer(json_codec.to_json, when_used="json"),
    WithJsonSchema({REF: "xnumber"}),
]
#: A free-form JSON object (metrics, stats, options): non-finite numbers as strings on
#: the wire, floats in Python; numpy values become plain ones.
JSONObject = Annotated[
    dict[str, Any],
    BeforeValidator(json_codec.from_json),
    PlainSerializer(json_codec.to_json, when_used="json"),
]
Seconds = Annotated[float, Field(ge=0.0)]
Timing = Annotated[
    dict[str, float], Field(description="Service times [s]: queue, plan/check, total.")
]


def schema_const(schema_id: str) -> Any:
    """The ``schema`` field of a reply: the constant ``schema_id``, its default."""
    return Annotated[Literal[schema_id], Field(alias="schema")]  # type: ignore[valid-type]


class Reply(BaseModel):
    """Base of the reply models: unknown keys refused, arrays allowed, encoded and decoded
    only through the model."""

    model_config = ConfigDict(
        extra="forbid",
        populate_by_name=True,
        arbitrary_types_allowed=True,
        ser_json_inf_nan="strings",
    )
    #: What a decoding error says the body was (``"plan reply"``).
    what: ClassVar[str] = "reply"

    def as_json(self) -> dict[str, Any]:
        """The JSON body (plain values; non-finite numbers as strings)."""
        return self.model_dump(mode="json", by_alias=True)

    def encode(self) -> bytes:
        """The UTF-8 wire bytes of :meth:`as_json`."""
        return json_codec.dumps(self.as_json()).encode("utf-8")

    @classmethod
    def decode(cls: type[R], obj: Any) -> R:
        """The model of a parsed body (client side).

        Raises
        ------
        ServiceError
            The body is not a valid reply of this kind.
        """
        try:
            return cls.model_validate(obj)
        except ValidationError as exc:
            first = exc.errors(include_url=False)[0]
            where = ".".join(str(p) for p in first["loc"]) or "the body"
            raise ServiceError(
                f"malformed {cls.what} from the service: {where}: {first['msg']}"
            ) from None

"""Declared models: pydantic v2 models whose validation errors are ours.

Requests, method options and solver settings are declared once as pydantic models
(subclasses of :class:`Declared`). A model validates on construction; every
:class:`pydantic.ValidationError` becomes one :class:`~models.errors.InvalidRequestError`
(or :class:`~models.errors.UnknownNameError`) whose ``field`` is the request path of the
first offending value (``task.samples.t[3]``, ``faults[0].time``, ``options.kp``) and whose
message names that path, the value (numbers to 4 significant digits) and the allowed range.

Scalar types used across the declarations (strict: ``true`` is not a number, ``"10"`` is
not a number, NaN and infinities are refused):

=================  ==========================================================
``Float``          a finite number (int or float)
``Int``            an integer (not a bool)
``Name``           ``[A-Za-z0-9][A-Za-z0-9_.-]{0,63}``, a full match (robot, task,
                   actuator names; never a path)
``Key``            an identifier ``[A-Za-z_][A-Za-z0-9_]{0,63}`` (option / parameter keys)
=================  ==========================================================

Custom validators raise :func:`custom_error` with a message in which :data:`HERE` stands
for the value's path and an optional ``sub`` path appended to the field (``.shape``).
"""

from __future__ import annotations

import functools
import re
import typing
from collections.abc import Mapping
from contextvars import ContextVar
from typing import Annotated, Any, ClassVar, TypeVar

from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Field,
    Strict,
    TypeAdapter,
    ValidationError,
)
from pydantic_core import PydanticCustomError

from models.errors import InvalidRequestError, UnknownNameError, UVMSPlannerError

__all__ = [
    "HERE",
    "Declared",
    "DeclaredRoot",
    "Float",
    "Int",
    "Key",
    "Name",
    "custom_error",
    "fmt",
    "full_match",
    "join_path",
    "request_error",
    "unknown_key",
    "validate_nested",
]

#: Placeholder for the value's path in custom error messages (replaced when reported).
HERE = "\x00"

NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.\-]{0,63}")
KEY_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}")

M = TypeVar("M", bound="Declared")


def full_match(pattern: str) -> str:
    """A JSON Schema ``pattern`` that matches whole strings only, in every regex dialect.

    ``^...$`` is not enough: Python's ``re`` (which the ``jsonschema`` package uses) lets
    ``$`` match before a final newline, so ``"leg-1\\n"`` would pass. The negative
    lookahead ``(?!\\n)`` after ``$`` refuses it there and is a no-op in ECMA-262.
    """
    return "^(?:" + pattern + r")$(?!\n)"


def fmt(x: Any) -> str:
    """A number for a message: 4 significant digits (``1e+300``, ``0.001``, ``12.5``)."""
    if isinstance(x, bool) or not isinstance(x, int | float):
        text = repr(x)
        return text if len(text) <= 48 else text[:45] + "..."
    if isinstance(x, int) and abs(x) < 10**6:
        return str(x)
    if isinstance(x, int) and abs(x) > 10**300:
        digits = int(x.bit_length() * 0.30103) + 1  # float() and str() may refuse it
        return f"an integer of about {digits} digits"
    return f"{float(x):.4g}"


def custom_error(message: str, sub: str = "", kind: str = "invalid") -> PydanticCustomError:
    """An error for a custom validator; ``message`` uses :data:`HERE` for the path.

    ``kind="unknown_name"`` reports an :class:`~models.errors.UnknownNameError`.
    """
    return PydanticCustomError(kind, "{message}", {"message": message, "sub": sub})


def _name(value: str) -> str:
    if not NAME_RE.fullmatch(value):
        raise custom_error(
            f"{HERE} must be a name of 1-64 characters [A-Za-z0-9_.-] starting with a letter "
            f"or digit, got {fmt(value)}"
        )
    return value


def _key(value: str) -> str:
    if not KEY_RE.fullmatch(value):
        raise custom_error(
            f"{HERE}: key {fmt(value)} must be an identifier [A-Za-z_][A-Za-z0-9_]* "
            "of at most 64 characters"
        )
    return value


Float = Annotated[float, Strict(), Field(allow_inf_nan=False)]
Int = Annotated[int, Strict()]
Name = Annotated[
    str,
    Strict(),
    AfterValidator(_name),
    Field(json_schema_extra={"pattern": full_match(NAME_RE.pattern)}),
]
Key = Annotated[
    str,
    Strict(),
    AfterValidator(_key),
    Field(json_schema_extra={"pattern": full_match(KEY_RE.pattern)}),
]


def join_path(prefix: str, loc: tuple[Any, ...]) -> str:
    """``("faults", 0, "time")`` under ``prefix`` as ``"faults[0].time"``."""
    out = prefix
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def _is_marker(part: Any) -> bool:
    """Loc entries that pydantic adds for its own validators, not request keys."""
    return isinstance(part, str) and (
        part == "[key]"
        or part.startswith(("function-", "constrained-", "json-or-python"))
        or part in ("int", "float", "str", "bool", "list", "tuple", "dict", "none")
        or "[" in part
    )


def _unwrap(tp: Any) -> list[Any]:
    """The model classes a field annotation can hold (through Optional, lists, dicts)."""
    origin = typing.get_origin(tp)
    if origin is Annotated:
        return _unwrap(typing.get_args(tp)[0])
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return [tp]
    out: list[Any] = []
    for arg in typing.get_args(tp):
        out += _unwrap(arg)
    return out


def _model_at(cls: type[BaseModel], loc: tuple[Any, ...]) -> type[BaseModel] | None:
    """The model class reached by walking ``loc`` from ``cls`` (None when lost)."""
    current: type[BaseModel] | None = cls
    for part in loc:
        if current is None:
            return None
        if isinstance(part, int):
            continue
        field = next((f for n, f in current.model_fields.items() if (f.alias or n) == part), None)
        if field is None:
            continue  # a dict key
        found = _unwrap(field.annotation)
        current = found[0] if found else None
    return current


def _allowed(cls: type[BaseModel] | None) -> list[str]:
    if cls is None:
        return []
    return sorted((f.alias or n) for n, f in cls.model_fields.items())


def unknown_key(path: str, allowed: Any = (), root: str = "the request") -> str:
    """The one wording of an unknown key, for every declared model and reader:
    ``"task.speed: unknown key 'speed' in task; allowed: ['name', 'params']"``.

    ``path`` is the key's full path, ``allowed`` the keys allowed beside it (none: not
    listed), ``root`` what a top-level key is in (``"the request"``, ``"the manifest"``)."""
    parent, _, key = path.rpartition(".")
    listed = sorted(allowed)
    tail = f"; allowed: {listed}" if listed else ""
    return f"{path}: unknown key {key!r} in {parent or root}{tail}"


def _describe(
    err: Mapping[str, Any], path: str, model: type[BaseModel] | None, root: str = "the request"
) -> str:
    kind, ctx, value = err["type"], err.get("ctx") or {}, err.get("input")
    where = path or root
    parent, _, key = path.rpartition(".")
    if kind == "missing":
        return f"{path}: missing required key {key!r} in {parent or root}"
    if kind == "extra_forbidden":
        return unknown_key(path, _allowed(model), root)
    bounds = {
        "greater_than": (">", "gt"),
        "greater_than_equal": (">=", "ge"),
        "less_than": ("<", "lt"),
        "less_than_equal": ("<=", "le"),
    }
    if kind in bounds:
        op, name = bounds[kind]
        return f"{where} = {fmt(value)} is out of range; must be {op} {fmt(ctx[name])}"
    if kind == "finite_number":
        return f"{where} must be finite, got {fmt(value)}"
    if kind in ("float_type", "float_parsing", "int_type", "int_parsing", "int_from_float"):
        what = "an integer" if kind.startswith("int") else "a number"
        return f"{where} must be {what}, got {type(value).__name__} {fmt(value)}"
    if kind == "bool_type":
        return f"{where} must be true or false, got {fmt(value)}"
    if kind == "string_type":
        return f"{where} must be a string, got {type(value).__name__}"
    if kind == "literal_error":
        return f"{where} must be one of {ctx.get('expected')}, got {fmt(value)}"
    if kind in ("too_long", "too_short"):
        limit = ctx.get("max_length") if kind == "too_long" else ctx.get("min_length")
        op = "at most" if kind == "too_long" else "at least"
        return f"{where} has {ctx.get('actual_length')} entries; {op} {limit} allowed"
    if kind in ("model_type", "model_attributes_type", "dict_type", "dataclass_type"):
        return f"{where} must be a JSON object, got {type(value).__name__}"
    if kind in ("list_type", "tuple_type", "iterable_type"):
        return f"{where} must be a list, got {type(value).__name__}"
    return f"{where}: {err['msg']}"


def request_error(
    exc: ValidationError, prefix: str = "", model: type[BaseModel] | None = None
) -> UVMSPlannerError:
    """The first error of a :class:`pydantic.ValidationError` as our exception.

    Parameters
    ----------
    exc
        The pydantic error.
    prefix
        Request path of the validated value (``"options"``); empty for a whole request.
    model
        The model class that was validated (to list allowed keys; a :class:`Declared`
        model's ``root`` names the top level and its ``error`` is the class raised, an
        unknown name aside).
    """
    err = exc.errors(include_url=False)[0]
    loc = tuple(p for p in err["loc"] if not _is_marker(p))
    ctx = err.get("ctx") or {}
    root = getattr(model, "root", "the request")
    field = join_path(prefix, loc) + str(ctx.get("sub", ""))
    if err["type"] in ("invalid", "unknown_name"):
        message = str(ctx["message"]).replace(HERE, join_path(prefix, loc) or root)
    else:
        found = _model_at(model, loc) if model else None
        message = _describe(err, join_path(prefix, loc), found, root)
    cls = getattr(model, "error", InvalidRequestError)
    if err["type"] == "unknown_name":
        cls = UnknownNameError
    return cls(message, field=field or None)


def validate_nested(kind: Any, value: Any) -> Any:
    """``value`` validated as ``kind`` (a model class or any type) from inside another
    model's validator: the first error is re-raised as a custom error at the current path
    (its message and ``field`` then name the full path, ``options.kp``), an unknown name
    staying an :class:`~models.errors.UnknownNameError`.

    For a field whose type depends on another field (a method's options, a named task's
    parameters)."""
    if isinstance(kind, type) and isinstance(value, kind):
        return value
    model = kind if isinstance(kind, type) and issubclass(kind, BaseModel) else None
    token = _NESTED.set(True)  # a DeclaredRoot's constructor leaves its error to us
    try:
        if model is not None:
            return model.model_validate(value)
        return _adapter(kind).validate_python(value)
    except ValidationError as exc:
        err = request_error(exc, HERE, model)
        kind_name = "unknown_name" if isinstance(err, UnknownNameError) else "invalid"
        sub = (err.field or HERE)[len(HERE) :]
        raise custom_error(err.message, sub=sub, kind=kind_name) from None
    finally:
        _NESTED.reset(token)


#: Set while :func:`validate_nested` validates (this thread or task only).
_NESTED: ContextVar[bool] = ContextVar("declared_nested", default=False)


@functools.cache
def _adapter(kind: Any) -> TypeAdapter:
    return TypeAdapter(kind)


class Declared(BaseModel):
    """Base of every declared model: frozen, unknown keys refused, errors as ours.

    Validate with :meth:`parse` (a mapping in, the model or an
    :class:`~models.errors.InvalidRequestError` out). ``where`` (class variable) is the
    request path the model sits at when it is parsed on its own (``"options"`` for method
    options); :meth:`parse` may be given the path explicitly. Constructing a nested model
    directly raises pydantic's own ``ValidationError``; top-level models derive from
    :class:`DeclaredRoot`, whose constructor raises ours too.
    """

    model_config = ConfigDict(
        extra="forbid",
        frozen=True,
        populate_by_name=True,
        arbitrary_types_allowed=True,
        validate_default=False,
    )
    where: ClassVar[str] = ""
    #: What a top-level key is in, in messages.
    root: ClassVar[str] = "the request"
    #: The exception raised for a bad value (an unknown name: UnknownNameError).
    error: ClassVar[type[UVMSPlannerError]] = InvalidRequestError

    @classmethod
    def parse(cls: type[M], data: Any, where: str | None = None) -> M:
        """Validate ``data`` (a mapping, an instance, or None for the defaults).

        Raises
        ------
        InvalidRequestError
            Naming the first offending field under ``where`` (default ``cls.where``).
        """
        if isinstance(data, cls):
            return data
        prefix = cls.where if where is None else where
        if data is None:
            data = {}
        if not isinstance(data, Mapping):
            raise cls.error(
                f"{prefix or cls.root} must be a JSON object, got {type(data).__name__}",
                field=prefix or None,
            )
        try:
            return cls.model_validate(dict(data))
        except ValidationError as exc:
            raise request_error(exc, prefix, cls) from None

    def replaced(self: M, **changes: Any) -> M:
        """A validated copy with some fields changed."""
        return type(self).parse({**self.model_dump(by_alias=True), **changes})


class DeclaredRoot(Declared):
    """A declared model that is never nested in another (a request, a set of options):
    its constructor raises :class:`~models.errors.InvalidRequestError` as :meth:`parse`
    does. (pydantic calls a custom ``__init__`` for nested models too, with the path
    lost: nested models must not have one.)"""

    def __init__(self, /, **data: Any) -> None:
        try:
            super().__init__(**data)
        except ValidationError as exc:
            if _NESTED.get():  # inside validate_nested: it names the path
                raise
            raise request_error(exc, type(self).where, type(self)) from None

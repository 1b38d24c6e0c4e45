"""The JSON Schema files of the wire bodies, generated from the declared models.

``service/schemas/<kind>.json`` (draft 2020-12) for every body: the requests from
:mod:`planner.requests`, the replies from :mod:`service.replies`. They are data shipped
with the package for clients in other languages; a test fails when they differ from what
:func:`generate` returns. After changing a model, rewrite them with::

    python -m service.schema_files
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

from pydantic import BaseModel
from pydantic.json_schema import GenerateJsonSchema

from models import json_codec
from planner.requests import ARRAY_DEFS, CheckRequest, PlanRequest
from planner.requests.arrays import resolve_refs
from service.replies import (
    XNUMBER,
    CheckReply,
    ErrorReply,
    PlanReplyBody,
    RobotsReply,
    StatusReply,
    TasksReply,
)

__all__ = ["SCHEMA_DIR", "generate", "main", "render", "write"]

SCHEMA_DIR = Path(__file__).parent / "schemas"
DRAFT = "https://json-schema.org/draft/2020-12/schema"

#: File stem -> the model it documents (``uvms-planner/<stem>/1``).
BODIES: dict[str, type[BaseModel]] = {
    "plan-request": PlanRequest,
    "plan-reply": PlanReplyBody,
    "check-request": CheckRequest,
    "check-reply": CheckReply,
    "error": ErrorReply,
    "robots-reply": RobotsReply,
    "tasks-reply": TasksReply,
    "status-reply": StatusReply,
}


class _Schema(GenerateJsonSchema):
    """Pydantic's generator without the titles it derives from attribute names."""

    def field_title_should_be_set(self, schema: Any) -> bool:
        return False


def generate() -> dict[str, dict[str, Any]]:
    """``{stem: schema}`` for every wire body."""
    out = {}
    for stem, model in BODIES.items():
        body = resolve_refs(model.model_json_schema(by_alias=True, schema_generator=_Schema))
        defs = {**body.pop("$defs", {}), **ARRAY_DEFS, "xnumber": XNUMBER}
        used = {k: v for k, v in defs.items() if f"#/$defs/{k}" in json_codec.dumps([body, defs])}
        schema = {"$schema": DRAFT, "$id": f"urn:uvms-planner:schema:{stem}:1", **body}
        if used:
            schema["$defs"] = dict(sorted(used.items()))
        out[stem] = schema
    return out


def render(schema: dict[str, Any]) -> str:
    """The file text of a schema (2-space indent, trailing newline)."""
    return json_codec.dumps(schema, indent=2) + "\n"


def write(directory: Path = SCHEMA_DIR) -> list[Path]:
    """Write every schema file into ``directory``; returns the paths written."""
    directory.mkdir(parents=True, exist_ok=True)
    paths = []
    for stem, schema in generate().items():
        path = directory / f"{stem}.json"
        path.write_text(render(schema), encoding="utf-8")
        paths.append(path)
    return paths


def main(argv: list[str] | None = None) -> int:
    """``python -m service.schema_files [DIR]``: regenerate the schema files."""
    args = sys.argv[1:] if argv is None else argv
    for path in write(Path(args[0]) if args else SCHEMA_DIR):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Decoding a 4 MiB plan request: the declared models (pydantic v2) against msgspec.

The requests are declared once as pydantic models (:mod:`planner.requests`); msgspec was
the other candidate. This measures, side by side in one run, the decode of a ``samples``
request close to the 4 MiB body limit in both array forms (nested JSON lists, compact
base64), as the service does it (strict JSON parse, then the model), and, when msgspec
is installed (``pip install msgspec``), an equivalent msgspec ``Struct`` decode of the
same parsed body and with msgspec's own parser (which, like pydantic's, would accept
duplicate keys). It also prints the error each gives for the same bad request.

    python benchmarks/requests.py            # JSON on stdout
"""

import json
import statistics
import sys
import time
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from models.errors import InvalidRequestError
from service import wire


def _median_ms(f: Any, n: int = 7) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def _bodies(seed: int = 0) -> dict[str, bytes]:
    rng = np.random.default_rng(seed)
    out = {}
    for form, k in (("nested", 50_000), ("compact", 95_000)):
        t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.01, 0.02, k - 1))])
        p = rng.normal(size=(k, 3))
        arrays = (
            (t.tolist(), p.tolist())
            if form == "nested"
            else (wire.encode_array(t), wire.encode_array(p))
        )
        body = {
            "schema": wire.PLAN_REQUEST,
            "robot": "odin",
            "method": "pseudoinverse",
            "task": {"samples": {"t": arrays[0], "p": arrays[1], "boundary": "rest"}},
        }
        out[form] = json.dumps(body).encode()
    return out


try:  # the other candidate, measured only where installed
    import msgspec
except ImportError:  # pragma: no cover
    msgspec = None

if msgspec is not None:

    class Compact(msgspec.Struct, forbid_unknown_fields=True):
        dtype: Literal["float64", "<f8"]
        shape: list[Annotated[int, msgspec.Meta(ge=0)]]
        data: str

    class Samples(msgspec.Struct, forbid_unknown_fields=True):
        t: list[float] | Compact
        p: list[Annotated[list[float], msgspec.Meta(min_length=3, max_length=3)]] | Compact
        boundary: Literal["natural", "rest"] = "natural"
        dt: Annotated[float, msgspec.Meta(gt=0)] | None = None

    class Task(msgspec.Struct, forbid_unknown_fields=True):
        samples: Samples

    class Request(msgspec.Struct, forbid_unknown_fields=True, rename={"schema_": "schema"}):
        schema_: Literal["uvms-planner/plan-request/1"]
        robot: Annotated[str, msgspec.Meta(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.\-]{0,63}$")]
        method: str
        task: Task


def main() -> int:
    limits = wire.WireLimits(max_payload_bytes=1 << 30)
    out: dict[str, Any] = {"body_MiB": {}, "decode_ms": {}}
    bad = {
        "schema": wire.PLAN_REQUEST,
        "robot": "odin",
        "method": "pseudoinverse",
        "task": {"samples": {"t": [0.0, 1.0, "x"], "p": [[0, 0, 0]] * 3}},
    }
    for form, body in _bodies().items():
        out["body_MiB"][form] = round(len(body) / 2**20, 2)
        row = {
            "strict_json_parse": _median_ms(lambda b=body: wire.loads(b, max_bytes=1 << 30)),
            "ours_parse_then_pydantic": _median_ms(
                lambda b=body: wire.decode_plan_request(b, limits=limits)
            ),
        }
        if msgspec is not None:
            row["parse_then_msgspec_convert"] = _median_ms(
                lambda b=body: msgspec.convert(wire.loads(b, max_bytes=1 << 30), Request)
            )
            row["msgspec_own_parser"] = _median_ms(
                lambda b=body: msgspec.json.decode(b, type=Request)
            )
        out["decode_ms"][form] = {k: round(v, 1) for k, v in row.items()}
    try:
        wire.decode_plan_request(json.dumps(bad).encode())
    except InvalidRequestError as exc:
        out["error_ours"] = {"field": exc.field, "message": exc.message}
    if msgspec is not None:
        try:
            msgspec.convert(bad, Request)
        except msgspec.ValidationError as exc:
            out["error_msgspec"] = str(exc)
    else:
        out["msgspec"] = "not installed (pip install msgspec) - only our decoder measured"
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())

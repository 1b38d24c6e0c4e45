"""The one JSON encoder (:mod:`models.json_codec`): strict JSON, one NaN convention."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from models import json_codec


def test_non_finite_numbers_are_the_three_strings_and_come_back():
    value = {"a": math.nan, "b": [math.inf, -math.inf, 1.5], "c": np.float64("nan")}
    text = json_codec.dumps(value)
    assert text == '{"a":"NaN","b":["Infinity","-Infinity",1.5],"c":"NaN"}'
    json.loads(text, parse_constant=lambda name: pytest.fail(f"bare {name}"))  # strict JSON
    back = json_codec.loads(text)
    assert math.isnan(back["a"]) and back["b"][:2] == [math.inf, -math.inf]


def test_numpy_values_become_plain_python_values():
    value = {
        "i": np.int64(3),
        "b": np.bool_(True),
        "f": np.float32(0.5),
        "a": np.arange(4.0).reshape(2, 2),
        "t": (1, 2),
        7: "key",
    }
    out = json_codec.plain(value)
    assert out == {
        "i": 3,
        "b": True,
        "f": 0.5,
        "a": [[0.0, 1.0], [2.0, 3.0]],
        "t": [1, 2],
        "7": "key",
    }
    assert type(out["i"]) is int and type(out["b"]) is bool and type(out["f"]) is float
    assert math.isnan(json_codec.plain({"x": math.nan})["x"])  # plain keeps floats floats


def test_other_objects_are_written_as_their_text_and_indent_is_readable():
    import datetime

    assert json_codec.dumps({"d": datetime.date(2026, 1, 2)}) == '{"d":"2026-01-02"}'
    assert json_codec.dumps({"k": [1]}, indent=1) == '{\n "k": [\n  1\n ]\n}'
    assert json_codec.dumps({"b": 1, "a": 2}, sort_keys=True) == '{"a":2,"b":1}'
    assert json_codec.dumps({"name": "Zürich"}) == '{"name":"Zürich"}'  # UTF-8, not \\u


def test_canonical_text_is_the_cache_key_text_of_earlier_versions():
    doc = {"b": [1.0, "x"], "a": {"n": None, "p": object.__name__}, "z": 0.1}
    expected = json.dumps(doc, sort_keys=True, separators=(",", ":"), default=str)
    assert json_codec.canonical(doc) == expected  # the keys on disk stay valid


finite_json = st.recursive(
    st.none() | st.booleans() | st.integers(-(10**12), 10**12) | st.floats() | st.text(max_size=8),
    lambda kids: (
        st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=5), kids, max_size=4)
    ),
    max_leaves=10,
)


@given(finite_json)
def test_dumps_then_loads_round_trips(value):
    text = json_codec.dumps(value)
    back = json_codec.loads(text)
    expected = json_codec.from_json(json_codec.to_json(value))

    def same(a, b):
        if isinstance(a, float) and isinstance(b, float):
            return (math.isnan(a) and math.isnan(b)) or a == b
        if isinstance(a, list) and isinstance(b, list):
            return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
        if isinstance(a, dict) and isinstance(b, dict):
            return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
        return a == b

    assert same(back, expected)

"""Property tests of the wire models and item readers (issue 9): anything at all either fails
with the one exception type the handlers catch, or is a message whose every number is finite
and storable (a DynamoDB number, the history table's 15-digit tick key)."""

from __future__ import annotations

import contextlib
import json
import math
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import BaseModel, ValidationError

from advisory.intersection_map import IntersectionMap
from advisory.messages import BSM, Advisory, PlatoonTask, SPaT
from advisory_cloud.models import (
    advisory_written_at,
    item_distances,
    item_to_advisory,
    item_to_bsm,
    item_to_intersection,
    num,
    tick_sort_key,
)

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**80), max_value=2**80),
    st.sampled_from([0.0, -0.0, 5e-324, 1e35, 1e300, 4.1e9, 4.2e9, 1e7, 163.8, 163.81]),
)
scalars = st.one_of(st.none(), st.booleans(), numbers, st.text(max_size=20))
json_values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=20,
)

BSM_KEYS = ("vehicle_id", "timestamp", "x", "y", "speed", "heading_deg", "accel", "length")


def _numbers(model: BaseModel) -> list[float]:
    out: list[float] = []

    def walk(v: Any) -> None:
        if isinstance(v, bool):
            return
        if isinstance(v, int | float):
            out.append(float(v))
        elif isinstance(v, dict):
            for x in v.values():
                walk(x)
        elif isinstance(v, list | tuple):
            for x in v:
                walk(x)

    walk(model.model_dump())
    return out


def _storable(model: BaseModel) -> None:
    for value in _numbers(model):
        assert math.isfinite(value)
        digits = num(value)["N"].replace("-", "").replace(".", "").lstrip("0")
        assert len(digits) <= 38  # DynamoDB's precision


@settings(max_examples=200, deadline=None)
@given(doc=st.fixed_dictionaries({k: json_values for k in BSM_KEYS}))
def test_any_bsm_document_validates_bounded_or_raises_validation_error(
    doc: dict[str, Any],
) -> None:
    try:
        bsm = BSM.model_validate(doc)
    except ValidationError:
        return
    _storable(bsm)


@settings(max_examples=150, deadline=None)
@given(value=json_values)
def test_any_json_is_a_bounded_message_or_a_validation_error(value: Any) -> None:
    text = json.dumps(value)
    for model in (SPaT, IntersectionMap, PlatoonTask, Advisory, BSM):
        try:
            msg = model.model_validate_json(text)
        except ValidationError:
            continue
        _storable(msg)


@settings(max_examples=150, deadline=None)
@given(
    ts=numbers,
    rest=st.lists(numbers, min_size=1, max_size=3),
)
def test_a_valid_spat_keeps_its_tick_within_the_sort_key(ts: Any, rest: list[Any]) -> None:
    doc = {
        "signal_id": "J",
        "timestamp": ts,
        "movements": {
            "g": {"state": "R", "min_end": rest[0], "max_end": rest[-1], "likely_end": rest[0]}
        },
        "plan": [{"green_groups": ["g"], "green_s": 1.0, "yellow_s": 0.0, "all_red_s": 0.0}],
    }
    try:
        spat = SPaT.model_validate(doc)
    except ValidationError:
        return
    assert len(tick_sort_key(spat.tick)) == 15


attribute = st.one_of(
    st.fixed_dictionaries({"S": st.one_of(st.text(max_size=40), json_values.map(json.dumps))}),
    st.fixed_dictionaries({"N": st.from_regex(r"-?[0-9]{1,5}(\.[0-9]{1,5})?(E[+-]?[0-9]{1,3})?")}),
    st.fixed_dictionaries({"S": st.sampled_from(["[" * 3000, '{"a":' * 1200, "[NaN]"])}),
    json_values,
)
items = st.dictionaries(
    st.sampled_from(
        ["vehicle_id", "ts", "bsm", "tick", "adv", "map", "plan", "signal_id", "distances"]
    ),
    attribute,
    max_size=9,
)


@settings(max_examples=250, deadline=None)
@given(item=items)
def test_item_readers_raise_only_value_error(item: dict[str, Any]) -> None:
    for reader in (
        item_to_bsm,
        item_to_advisory,
        item_to_intersection,
        item_distances,
        advisory_written_at,
    ):
        with contextlib.suppress(ValueError):  # the one type the readers may raise
            reader(item)

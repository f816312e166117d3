"""The output files' point-list text: the characters json.dumps writes, from a kernel."""

import json

import numpy as np
import pytest

from segmap.jsontext import dumps_with_raw, json_bytes, placeholder, point_list_texts


def _json_lists(points, starts, decimals):
    return [json.dumps(np.round(points[a:b], decimals).tolist())
            for a, b in zip(starts[:-1], starts[1:])]


@pytest.mark.parametrize("decimals", [0, 1, 4, 6, 9])
def test_point_lists_are_the_text_json_writes(decimals):
    rng = np.random.default_rng(decimals)
    for _ in range(50):
        n = int(rng.integers(1, 200))
        points = 10.0 ** rng.uniform(-8, 8, size=(n, 2)) * rng.choice([-1, 1], size=(n, 2))
        # Zeros of both signs, values that round to -0.0, ties, exponent-form values.
        points[rng.random((n, 2)) < 0.05] = 0.0
        points[rng.random((n, 2)) < 0.05] = -0.0
        points[rng.random((n, 2)) < 0.05] = -3e-10
        points[rng.random((n, 2)) < 0.05] = 12.5
        points[rng.random((n, 2)) < 0.05] = 4.2e-5
        cuts = np.sort(rng.choice(np.arange(1, n), size=min(n - 1, 3), replace=False)) \
            if n > 1 else np.zeros(0, dtype=np.int64)
        starts = np.r_[0, cuts, n].astype(np.int64)
        texts = point_list_texts(points, starts, decimals)
        if np.all(np.abs(points) * 10.0 ** decimals < 1e15):
            assert texts == _json_lists(points, starts, decimals)
        else:
            assert texts is None


def test_point_lists_refuse_what_json_refuses_or_spells_otherwise():
    starts = np.array([0, 2], dtype=np.int64)
    assert point_list_texts(np.array([[1.0, np.nan], [0.0, 0.0]]), starts, 6) is None
    assert point_list_texts(np.array([[1.0, np.inf], [0.0, 0.0]]), starts, 6) is None
    assert point_list_texts(np.array([[1e10, 0.0], [0.0, 0.0]]), starts, 6) is None
    assert point_list_texts(np.zeros((0, 2)), np.array([0, 0], dtype=np.int64), 6) == ["[]"]


def test_raw_texts_go_where_their_placeholders_are():
    points = np.array([[0.1, -2.0], [3e-5, 1234.5678901]])
    texts = point_list_texts(points, np.array([0, 1, 2], dtype=np.int64), 6)
    record = {"a": [placeholder(0), {"b": placeholder(1)}], "c": "text \\u0000 kept"}
    expected = {"a": [np.round(points[:1], 6).tolist(), {"b": np.round(points[1:], 6).tolist()}],
                "c": "text \\u0000 kept"}
    assert dumps_with_raw(record, texts) == json_bytes(expected)

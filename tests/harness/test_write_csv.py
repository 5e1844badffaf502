"""``write_csv`` writes the bytes pandas' ``to_csv(index=False, float_format=...)`` writes, for every frame."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from eecosim.engine.results import write_csv


def _same(df, tmp_path, float_format="%.10g"):
    a, b = tmp_path / "pandas.csv", tmp_path / "ours.csv"
    df.to_csv(a, index=False, float_format=float_format)
    write_csv(b, df, float_format=float_format)
    assert b.read_bytes() == a.read_bytes()


EDGE = [0.0, -0.0, 1.0, -1.5, 1e-300, 5e-324, -5e-324, 1.7976931348623157e308, math.inf, -math.inf, 0.1, 1 / 3,
        123456789.123456789, 2.5e-7, 1e16, -1e-5]


@pytest.mark.parametrize("float_format", ["%.10g", "%.6g", "%.17g"])
def test_float_int_and_bool_columns_edge_values(tmp_path, float_format):
    n = len(EDGE)
    with np.errstate(over="ignore"):   # the largest double is inf in float32
        f32 = np.array(EDGE, dtype=np.float32)
    df = pd.DataFrame({"time": np.arange(n) * 1e-3, "x": EDGE, "f32": f32,
                       "i": np.arange(n, dtype=np.int64) * (2 ** 40) - 7, "u": np.arange(n, dtype=np.uint8),
                       "on": np.arange(n) % 3 == 0})
    _same(df, tmp_path, float_format)


def test_rows_with_nan_are_written_empty_where_pandas_writes_them_empty(tmp_path):
    x = np.linspace(0, 1, 50)
    y = x.copy()
    y[[0, 7, 49]] = np.nan
    _same(pd.DataFrame({"a": x, "b": y, "c": np.arange(50), "d": np.where(x > 0.5, np.nan, -x)}), tmp_path)


@pytest.mark.parametrize("df", [
    pd.DataFrame({"name": ["hand", "chest"], "v": [0.1, 0.2]}),             # text: pandas' way
    pd.DataFrame({"a,b": [1.0, 2.0], "c": [3.0, 4.0]}),                   # a name that needs quoting
    pd.DataFrame({'q"': [1.0], "c": [3.0]}),
    pd.DataFrame({"a": [], "b": []}, dtype=float),                        # no rows: the header alone
    pd.DataFrame([[1.0, 2.0]], columns=["a", "a"]),                       # a repeated name
    pd.DataFrame({0: [1.0], 1: [2.0]}),                                   # names that are not text
], ids=["text", "comma", "quote", "empty", "repeated", "int-names"])
def test_frames_pandas_writes_differently_are_written_by_pandas(df, tmp_path):
    _same(df, tmp_path)


def test_a_reference_solution_is_written_as_pandas_writes_it(tmp_path, reference):
    *_, df, _ = reference("fig4")
    _same(df, tmp_path)

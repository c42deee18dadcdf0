"""Reading the evaluation jobs' parquet tables back as one table."""

import pandas as pd
import pytest

from flynn.errors import FlynnError
from flynn.evaluate.frames import read_frames
from flynn.io import write_parquet


def test_shards_are_concatenated_in_file_order_with_a_fresh_index(tmp_path):
    first = pd.DataFrame({"seed": [3, 1], "spl": [0.5, 0.0]})
    second = pd.DataFrame({"seed": [2], "spl": [1.0]}, index=[7])
    write_parquet(tmp_path / "a.parquet", first)
    write_parquet(tmp_path / "b.parquet", second)
    merged = read_frames([tmp_path / "b.parquet", tmp_path / "a.parquet"])
    expected = pd.DataFrame({"seed": [2, 3, 1], "spl": [1.0, 0.5, 0.0]})
    pd.testing.assert_frame_equal(merged, expected, check_exact=True)
    assert read_frames([]).empty


def test_an_unreadable_file_is_named_in_one_line(tmp_path):
    bad = tmp_path / "bad.parquet"
    bad.write_text("not parquet")
    with pytest.raises(FlynnError, match=r"bad\.parquet: not a readable table of") as error:
        read_frames([bad])
    assert "\n" not in str(error.value)

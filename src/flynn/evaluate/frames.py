"""The evaluation jobs' tables read back: parquet files of episodes or trajectories, one table.

Kept apart from the analysis (which imports plotting and statistics) so that merging a
condition's shards loads only pandas."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from flynn.io import read_parquet


def read_frames(paths: Sequence[str | Path]) -> pd.DataFrame:
    """Concatenate parquet files (episodes or trajectories), rows in file order with a fresh
    index; an empty frame for no files; a one-line error names a file that cannot be read."""
    frames = [read_parquet(path, "table of episodes or steps (parquet)") for path in paths]
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()

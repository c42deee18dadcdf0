"""The evaluation jobs' tables read back: parquet files of episodes or trajectories, one table.

Kept apart from the analysis (which imports plotting and statistics) so that merging a
condition's shards loads only pandas."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from flynn.errors import FlynnError


def read_frames(paths: Sequence[str | Path]) -> pd.DataFrame:
    """Concatenate parquet files (episodes or trajectories), rows in file order with a fresh
    index; an empty frame for no files; a one-line error names a file that cannot be read."""
    frames = []
    for path in paths:
        try:
            frames.append(pd.read_parquet(path))
        except (OSError, ValueError) as error:
            raise FlynnError(f"{path}: not a readable parquet file ({error})") from None
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()

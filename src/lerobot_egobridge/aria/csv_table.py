"""Strict CSV loading shared by the MPS readers: columns are selected by name, and every
problem (missing file, missing column, non-numeric or NaN cell, bad timestamps) becomes
one EgoBridgeError that names the file, because a silently coerced cell becomes a wrong action."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from lerobot_egobridge.errors import EgoBridgeError


def read_csv(path: Path) -> pd.DataFrame:
    """Whole CSV as a DataFrame, or a EgoBridgeError naming the file."""
    if not path.is_file():
        raise EgoBridgeError(f"{path}: file not found")
    try:
        frame = pd.read_csv(path, low_memory=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, OSError) as err:
        raise EgoBridgeError(f"{path}: unreadable CSV ({str(err).splitlines()[0]})") from None
    if frame.empty:
        raise EgoBridgeError(f"{path}: no data rows")
    return frame


def require_columns(path: Path, frame: pd.DataFrame, columns: list[str]) -> None:
    """Fail on the first required column that is absent."""
    missing = [c for c in columns if c not in frame.columns]
    if missing:
        more = f" (and {len(missing) - 1} more)" if len(missing) > 1 else ""
        raise EgoBridgeError(f"{path}: missing column '{missing[0]}'{more}")


def float_columns(path: Path, frame: pd.DataFrame, columns: list[str]) -> np.ndarray:
    """(N, len(columns)) float64; a non-numeric, empty or NaN/inf cell is an error naming its row."""
    require_columns(path, frame, columns)
    values = frame[columns].apply(pd.to_numeric, errors="coerce").to_numpy(dtype=np.float64)
    bad = ~np.isfinite(values)
    if bad.any():
        row, col = np.argwhere(bad)[0]
        raise EgoBridgeError(f"{path}: row {row + 2} column '{columns[col]}' is not a finite number")
    return values


def timestamps_us_to_ns(path: Path, frame: pd.DataFrame, column: str, max_median_step_s: float) -> np.ndarray:
    """Integer µs column -> int64 ns, strictly increasing.

    A median step above ``max_median_step_s`` means the column is not µs at the stream's
    rate (typically it holds ns), which would otherwise clamp every query to one sample.
    """
    require_columns(path, frame, [column])
    raw = pd.to_numeric(frame[column], errors="coerce").to_numpy(dtype=np.float64)
    bad = ~np.isfinite(raw)
    if bad.any():
        raise EgoBridgeError(f"{path}: row {int(np.argmax(bad)) + 2} column '{column}' is not a number")
    t_us = raw.astype(np.int64)
    steps = np.diff(t_us)
    if (steps <= 0).any():
        row = int(np.argmax(steps <= 0)) + 3
        raise EgoBridgeError(f"{path}: '{column}' is not strictly increasing at row {row}")
    if steps.size and np.median(steps) * 1e-6 > max_median_step_s:
        raise EgoBridgeError(
            f"{path}: '{column}' median step is {np.median(steps) * 1e-6:.3g} s; "
            "expected microseconds (values look like nanoseconds)"
        )
    return t_us * 1000

"""Per-period records that grow with the time flown, not with the time limit.

A flight's series (:mod:`quadbug_mj.mission.flight`), the planner's scans and m-lines
(:mod:`quadbug_mj.mission.assembly`) and a disturbed world's estimates and wind
(:mod:`quadbug_mj.disturbances`) start with :data:`RECORD_CHUNK_ROWS` rows (or fewer,
when the limit allows fewer periods) and double when full, so a 24 h limit reserves
nothing up front and the resident memory follows the rows written.
"""

from __future__ import annotations

import numpy as np

__all__ = ["RECORD_CHUNK_ROWS", "grown_rows"]

#: Rows of a per-period record before it first doubles.
RECORD_CHUNK_ROWS = 3000


def grown_rows(a: np.ndarray, rows: int, fill: float | None = None) -> np.ndarray:
    """``a`` copied into the first rows of a new array of ``rows`` rows (``a`` itself
    when it already has that many). The rows after it are left uninitialised (``fill``
    None: they are written before they are read, and untouched memory is not resident)
    or set to ``fill``."""
    if rows <= len(a):
        return a
    b = np.empty((rows,) + a.shape[1:], a.dtype) if fill is None else np.full((rows,) + a.shape[1:], fill, a.dtype)
    b[:len(a)] = a
    return b

"""Generated maps and the geometric truth of any map.

Interface:

* :func:`generate_map` ``(family, seed, path)``: write one map of a family
  (:data:`FAMILIES`: boxes, forest, city, rooms; :mod:`.families`) and return
  it loaded with its :class:`Truth`;
* :func:`map_truth` ``(map_spec)``: ``reachable`` and ``shortest_path_m`` of any
  map for the vehicle's disc grown by :data:`MIN_CLEARANCE_M` (:mod:`.truth`).
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

from quadbug_mj.maps.generators.families import (ENDPOINT_CLEARANCE_M, FAMILIES, Layout, Obstacle, layout,
    to_mjcf)
from quadbug_mj.maps.generators.truth import MIN_CLEARANCE_M, Truth, map_truth, marginal_band_m

if TYPE_CHECKING:  # loading imports mujoco: not at import time
    from quadbug_mj.maps.loading import MapSpec

__all__ = ["FAMILIES", "MIN_CLEARANCE_M", "marginal_band_m", "ENDPOINT_CLEARANCE_M", "Truth", "Layout", "Obstacle",
           "layout", "to_mjcf", "map_truth", "generate_map", "map_text"]


def map_text(family: str, seed: int) -> str:
    """The MJCF text of ``family`` for ``seed`` (ValueError for a bad family or seed)."""
    return to_mjcf(layout(family, seed))


def generate_map(family: str, seed: int, path: str | Path) -> tuple["MapSpec", Truth]:
    """Write the map of ``family`` for ``seed`` to ``path`` (atomically: a reader
    never sees half a file, and two processes writing the same map agree), load it
    back and compute its truth from the file's geometry.

    Raises:
        ValueError: bad family or seed. OSError: the folder cannot be written.
    """
    text = map_text(family, seed)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".partial", dir=path.parent)
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    from quadbug_mj.maps.loading import load_map  # here: maps imports mujoco (the CLI sets its GL backend first)
    spec = load_map(path)
    return spec, map_truth(spec)

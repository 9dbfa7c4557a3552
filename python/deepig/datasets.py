"""Real measured fields and the named tasks built on them (paper Sec. V-E's real-data case).

The paper maps a measured magnetic field; no such field can be downloaded here, so the
real-data task uses a real measured raster that ships inside an installed package:

``terrain``
    the Jacksboro fault digital elevation model distributed with matplotlib as
    ``mpl-data/sample_data/jacksboro_fault_dem.npz`` (344 x 403 cells, elevations
    236-1076 m; USGS elevation data, as credited in matplotlib's sample data). Each
    episode takes a random window of ``(rows * 8) x (cols * 8)`` cells (80 x 80 on the
    10 x 10 grid), block-averages it onto the grid and min-max scales it to ``[0, A]``
    (the ``dataset`` generator; behaviour spec, section Generators).

:data:`TASKS` maps every task name accepted by :class:`deepig.Trainer`,
:func:`deepig.evaluate` and the ``deepig`` command to its config fields.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

#: Block size of the ``terrain`` task: grid cells are means of 8 x 8 DEM cells.
TERRAIN_BLOCK = 8


@lru_cache(maxsize=1)
def terrain() -> np.ndarray:
    """The Jacksboro fault elevation raster (float64, metres), read from matplotlib."""
    try:
        from matplotlib import cbook
    except ImportError as e:  # pragma: no cover - matplotlib is a dependency
        raise ImportError("the terrain task reads its raster from matplotlib") from e
    with cbook.get_sample_data("jacksboro_fault_dem.npz") as data:
        raster = np.asarray(data["elevation"], dtype=np.float64)
    raster.setflags(write=False)
    return raster


#: Task names and the config fields they set (callables are evaluated on use).
TASKS: dict[str, dict[str, Any]] = {
    "boxes": {"generator": "boxes"},
    "gaussian": {"generator": "gaussian"},
    "gp": {"generator": "gp"},
    "terrain": {"generator": "dataset", "dataset": terrain, "dataset_block": TERRAIN_BLOCK},
}


def task_fields(task: str) -> dict[str, Any]:
    """Config fields of a named task (:data:`TASKS`); ValueError for an unknown name."""
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; known tasks: {', '.join(TASKS)}")
    return {k: (v() if callable(v) else v) for k, v in TASKS[task].items()}

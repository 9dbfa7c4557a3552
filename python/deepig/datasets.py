"""Measured fields: the built-in tasks, users' own rasters, and tasks made from them.

The paper maps a measured magnetic field; no such field can be downloaded here, so the
built-in real-data task uses a real measured raster that ships inside an installed
package:

``terrain``
    the Jacksboro fault digital elevation model distributed with matplotlib as
    ``mpl-data/sample_data/jacksboro_fault_dem.npz`` (344 x 403 cells, elevations
    236-1076 m; USGS elevation data, as credited in matplotlib's sample data). Each
    episode takes a random window of ``(rows * 8) x (cols * 8)`` cells (80 x 80 on the
    10 x 10 grid), block-averages it onto the grid and min-max scales it to ``[0, A]``
    (the ``dataset`` generator; behaviour spec, section Generators).

A user's own field (docs/datasets.md) goes from a file to a task in two calls::

    raster = deepig.datasets.load_raster("dem.tif")          # GeoTIFF, netCDF, .npy
    fields = deepig.datasets.cut_fields(raster, rows=10, cols=10, block=4)
    deepig.datasets.register_task("my_dem", fields, order="sequential", source="dem.tif")
    deepig.evaluate(["meander", policy], task="my_dem", episodes=len(fields))

With ``order="sequential"`` episode ``i`` of :func:`deepig.evaluate` takes field ``i``
(module ``deepig.evaluate``); with ``"random"`` each episode draws one.

:data:`TASKS` maps every task name accepted by :class:`deepig.Trainer`,
:func:`deepig.evaluate` and the ``deepig`` command to its config fields.
"""

from __future__ import annotations

import hashlib
from functools import lru_cache
from pathlib import Path
from typing import Any, Optional, Sequence, Union

import numpy as np

from deepig._checks import check_int
from deepig.config import make_config

#: Block size of the ``terrain`` task: grid cells are means of 8 x 8 DEM cells.
TERRAIN_BLOCK = 8

#: Suffixes read with rasterio (GDAL) and with xarray (netCDF / HDF5).
RASTERIO_SUFFIXES = (".tif", ".tiff", ".gtiff", ".asc", ".img", ".vrt")
XARRAY_SUFFIXES = (".nc", ".nc4", ".netcdf", ".cdf", ".h5", ".hdf5")

#: The most memory :func:`cut_fields` may return.
MAX_FIELDS_BYTES = 4 * 10**9

#: The tasks every installation has; :func:`register_task` never replaces them.
BUILTIN_TASKS = ("boxes", "gaussian", "gp", "terrain")

Rasters = Union[np.ndarray, Sequence[np.ndarray]]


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

#: Where each dataset task's rasters came from (recorded with results).
SOURCES: dict[str, str] = {
    "terrain": "matplotlib sample_data/jacksboro_fault_dem.npz (USGS elevation, 344 x 403)",
}


def task_fields(task: str) -> dict[str, Any]:
    """Config fields of a named task (:data:`TASKS`); ValueError for an unknown name."""
    if not isinstance(task, str) or task not in TASKS:
        raise ValueError(
            f"unknown task {task!r}; known tasks: {', '.join(TASKS)} "
            "(deepig.datasets.register_task adds your own)"
        )
    return {k: (v() if callable(v) else v) for k, v in TASKS[task].items()}


# --- rasters ---------------------------------------------------------------------------


def _as_stack(fields: Any, what: str = "fields") -> list[np.ndarray]:
    """A list of 2-D float64 arrays from a 2-D array, a 3-D stack or a list of 2-D arrays."""
    if isinstance(fields, (str, bytes, Path)) or fields is None:
        raise TypeError(
            f"{what}: expected a 2-D array, a 3-D stack or a list of 2-D arrays, got "
            f"{type(fields).__name__}"
        )
    if isinstance(fields, np.ndarray) or not isinstance(fields, (list, tuple)):
        try:
            arr = np.asarray(fields, dtype=np.float64)
        except (TypeError, ValueError):
            raise TypeError(f"{what}: not an array of numbers (a 2-D raster or a stack)") from None
        if arr.ndim == 2:
            out = [arr]
        elif arr.ndim == 3:
            out = list(arr)
        else:
            raise ValueError(
                f"{what}: expected a 2-D raster or a 3-D stack (fields, rows, cols), got an "
                f"array of shape {arr.shape}"
            )
    else:
        out = []
        for i, item in enumerate(fields):
            try:
                a = np.asarray(item, dtype=np.float64)
            except (TypeError, ValueError):
                raise TypeError(f"{what}[{i}]: not an array of numbers (a 2-D raster)") from None
            if a.ndim != 2:
                raise ValueError(f"{what}[{i}]: expected a 2-D raster, got shape {a.shape}")
            out.append(a)
    if not out:
        raise ValueError(f"{what}: empty; give at least one raster")
    for i, a in enumerate(out):
        if a.size == 0:
            raise ValueError(f"{what}[{i}]: empty raster (shape {a.shape})")
    return out


def fingerprint(fields: Rasters) -> str:
    """SHA-256 of the rasters' shapes and float64 values: the same fields, the same hash."""
    h = hashlib.sha256()
    for a in _as_stack(fields):
        a = np.ascontiguousarray(a, dtype=np.float64)
        h.update(np.asarray(a.shape, dtype=np.int64).tobytes())
        h.update(a.tobytes())
    return h.hexdigest()


def describe(fields: Rasters, source: Optional[str] = None) -> dict[str, Any]:
    """What results record about a dataset: count, shape(s), content hash, source."""
    stack = _as_stack(fields)
    shapes = {tuple(int(s) for s in a.shape) for a in stack}
    out: dict[str, Any] = {"rasters": len(stack)}
    if len(shapes) == 1:
        out["shape"] = list(next(iter(shapes)))
    else:
        out["shapes"] = [list(a.shape) for a in stack]
    out["sha256"] = fingerprint(stack)
    out["source"] = source
    return out


def _window(raster_shape: tuple[int, int], window: Any, path: str) -> tuple[slice, slice]:
    """Row and column slices of ``window = (row, col, height, width)`` inside the raster."""
    if isinstance(window, (str, bytes)) or not hasattr(window, "__len__") or len(window) != 4:
        raise TypeError(
            f"window: expected (row, col, height, width) in raster cells, got {window!r}"
        )
    r0, c0, h, w = (check_int(f"window[{i}]", v, 0, 2**31 - 1) for i, v in enumerate(window))
    rows, cols = raster_shape
    if h < 1 or w < 1 or r0 < 0 or c0 < 0 or r0 + h > rows or c0 + w > cols:
        raise ValueError(
            f"window: {window!r} does not lie inside {path}'s {rows} x {cols} raster "
            "(row, col >= 0, height, width >= 1, row + height <= rows, col + width <= cols)"
        )
    return slice(r0, r0 + h), slice(c0, c0 + w)


def _read_rasterio(path: Path, band: int, window: Optional[Sequence[int]]) -> np.ndarray:
    try:
        import rasterio
        from rasterio.errors import RasterioIOError
    except ImportError as e:
        raise ImportError(
            f"reading {path} needs rasterio: pip install 'deepig[geo]' (or rasterio)"
        ) from e
    try:
        with rasterio.open(path) as src:
            if not 1 <= band <= src.count:
                raise ValueError(f"band: {path} has bands 1..{src.count}, got {band}")
            win = None
            if window is not None:  # only the window is read
                from rasterio.windows import Window

                rs, cs = _window((src.height, src.width), window, str(path))
                win = Window(cs.start, rs.start, cs.stop - cs.start, rs.stop - rs.start)
            data = src.read(band, masked=True, window=win)
    except RasterioIOError as e:
        raise ValueError(f"{path}: not a raster rasterio can read ({e})") from None
    values = np.asarray(data.filled(np.nan) if np.ma.isMaskedArray(data) else data, np.float64)
    return values


def _read_xarray(
    path: Path, variable: Optional[str], band: int, window: Optional[Sequence[int]]
) -> np.ndarray:
    try:
        import xarray as xr
    except ImportError as e:
        raise ImportError(
            f"reading {path} needs xarray and a netCDF engine: pip install 'deepig[geo]'"
        ) from e
    try:
        ds = xr.open_dataset(path, mask_and_scale=True)
    except Exception as e:  # xarray raises ValueError/OSError/KeyError by engine
        raise ValueError(f"{path}: not a netCDF/HDF5 file xarray can read ({e})") from None
    with ds:
        names = [n for n, v in ds.data_vars.items() if v.ndim >= 2]
        if variable is None:
            if len(names) != 1:
                raise ValueError(
                    f"variable: {path} holds {len(names)} gridded variables "
                    f"({', '.join(map(str, names)) or 'none'}); name one"
                )
            variable = str(names[0])
        if variable not in ds.data_vars:
            raise ValueError(
                f"variable: {path} has no variable {variable!r}; its gridded variables: "
                f"{', '.join(map(str, names)) or 'none'}"
            )
        da = ds[variable]
        if da.ndim > 2:
            lead_shape = da.shape[:-2]
            lead = int(np.prod(lead_shape))
            if not 1 <= band <= lead:
                raise ValueError(
                    f"band: {path}:{variable} has shape {da.shape}; band picks one of its "
                    f"{lead} 2-D layers (1..{lead}), got {band}"
                )
            # Only that layer is read (lazily indexed); the last two dims are (y, x).
            index = np.unravel_index(band - 1, lead_shape)
            da = da.isel({dim: int(i) for dim, i in zip(da.dims[:-2], index)})
        elif band != 1:
            raise ValueError(f"band: {path}:{variable} is 2-D, so band must be 1")
        if window is not None:
            rs, cs = _window(da.shape, window, f"{path}:{variable}")
            da = da.isel({da.dims[0]: rs, da.dims[1]: cs})
        values = np.asarray(da.values, np.float64)
    return values


def load_raster(
    path: Union[str, Path],
    band: int = 1,
    variable: Optional[str] = None,
    window: Optional[Sequence[int]] = None,
    nodata: str = "refuse",
) -> np.ndarray:
    """Reads one 2-D layer of a raster file as float64 (rows, cols).

    GeoTIFF and the other GDAL formats of :data:`RASTERIO_SUFFIXES` are read with
    rasterio, netCDF / HDF5 (:data:`XARRAY_SUFFIXES`) with xarray (the ``geo`` extra:
    ``pip install 'deepig[geo]'``); ``.npy`` and ``.npz`` with numpy.

    Args:
        path: the file.
        band: 1-based band (GeoTIFF) or 2-D layer of a variable with leading dims (netCDF).
        variable: the netCDF variable (``.npz``: the array name); default: the only one.
        window: ``(row, col, height, width)`` in raster cells; default: the whole raster.
        nodata: what to do with cells that hold no value (the file's nodata value, a
            netCDF ``_FillValue``, NaN or inf): ``"refuse"`` raises ValueError naming the
            file and the count; ``"nan"`` returns them as NaN (:func:`cut_fields` then
            skips the windows that touch them). A raster with no value at all is refused.

    Raises:
        ValueError: not a raster, a bad band/variable/window, nodata cells (``refuse``).
        ImportError: the reader library is missing.
    """
    if nodata not in ("refuse", "nan"):
        raise ValueError(f"nodata: expected 'refuse' or 'nan', got {nodata!r}")
    band = check_int("band", band, 1, 2**31 - 1)
    if not isinstance(path, (str, Path)):
        raise TypeError(f"path must be a str or Path, got {type(path).__name__}")
    if variable is not None and not isinstance(variable, str):
        raise TypeError(f"variable must be a str, got {type(variable).__name__}")
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{path}: no such file" + (" (a directory)" if path.is_dir() else ""))
    suffix = path.suffix.lower()
    if suffix == ".npy":
        try:
            values = np.load(path, allow_pickle=False)
        except ValueError as e:
            raise ValueError(f"{path}: not a numpy array file ({e})") from None
    elif suffix == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                keys = list(z.keys())
                if variable is None and len(keys) != 1:
                    raise ValueError(f"variable: {path} holds arrays {keys}; name one")
                key = variable if variable is not None else keys[0]
                if key not in keys:
                    raise ValueError(f"variable: {path} has no array {key!r}; it has {keys}")
                values = z[key]
        except (OSError, EOFError) as e:
            raise ValueError(f"{path}: not a numpy .npz file ({e})") from None
    elif suffix in XARRAY_SUFFIXES:
        values = _read_xarray(path, variable, int(band), window)
        window = None  # applied while reading
    else:
        values = _read_rasterio(path, int(band), window)
        window = None  # applied while reading
    try:
        values = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{path}: its values are not numbers") from None
    if values.ndim == 3 and suffix in (".npy", ".npz"):
        if not 1 <= band <= values.shape[0]:
            raise ValueError(f"band: {path} holds {values.shape[0]} layers, got {band}")
        values = values[band - 1]
    if values.ndim != 2 or values.size == 0:
        raise ValueError(f"{path}: expected a 2-D raster, got an array of shape {values.shape}")
    if window is not None:
        rs, cs = _window(values.shape, window, str(path))
        values = values[rs, cs]
    bad = ~np.isfinite(values)
    count = int(bad.sum())
    if count == values.size:
        raise ValueError(f"{path}: every one of its {values.size} cells is nodata / NaN")
    if count:
        if nodata == "refuse":
            raise ValueError(
                f"{path}: {count} of {values.size} cells are nodata / NaN; pass "
                "nodata='nan' to keep them as NaN (cut_fields skips the windows they touch)"
            )
        values = np.where(bad, np.nan, values)
    return np.ascontiguousarray(values)


def cut_fields(
    raster: np.ndarray,
    rows: int = 10,
    cols: int = 10,
    block: int = 1,
    stride: Optional[int] = None,
) -> np.ndarray:
    """Cuts a raster into fields for the ``dataset`` generator: a (n, rows*block, cols*block) stack.

    Windows of ``(rows * block) x (cols * block)`` raster cells start every ``stride``
    cells (default: the window's size, so windows do not overlap), row-major from the
    top-left corner; a window touching a NaN (nodata) cell is left out. With
    ``dataset_block=block`` each window becomes one rows x cols field.

    Raises:
        ValueError: not a 2-D raster, a window larger than the raster, or every window
            touching nodata.
    """
    for name, v in (("rows", rows), ("cols", cols), ("block", block)):
        check_int(name, v, 1, 4096)
    try:
        a = np.asarray(raster, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError("raster: expected a 2-D array of numbers") from None
    if a.ndim != 2 or a.size == 0:
        raise ValueError(f"raster: expected a 2-D array, got shape {a.shape}")
    h, w = int(rows) * int(block), int(cols) * int(block)
    if h > a.shape[0] or w > a.shape[1]:
        raise ValueError(
            f"raster: the {h} x {w} window (rows x block, cols x block) is larger than the "
            f"{a.shape[0]} x {a.shape[1]} raster"
        )
    if stride is None:
        sr, sc = h, w
    else:
        sr = sc = check_int("stride", stride, 1, 2**31 - 1)
    count = ((a.shape[0] - h) // sr + 1) * ((a.shape[1] - w) // sc + 1)
    if count * h * w * 8 > MAX_FIELDS_BYTES:
        raise ValueError(
            f"stride: {count} windows of {h} x {w} cells would take {count * h * w * 8 / 1e9:.1f}"
            f" GB, more than {MAX_FIELDS_BYTES / 1e9:.0f} GB; use a larger stride"
        )
    out = [
        a[r : r + h, c : c + w]
        for r in range(0, a.shape[0] - h + 1, sr)
        for c in range(0, a.shape[1] - w + 1, sc)
    ]
    kept = [f for f in out if np.isfinite(f).all()]
    if not kept:
        raise ValueError(
            f"raster: every one of its {len(out)} windows of {h} x {w} cells touches a "
            "nodata / NaN cell"
        )
    return np.ascontiguousarray(np.stack(kept))


# --- users' own tasks ------------------------------------------------------------------


def register_task(
    name: str,
    fields: Rasters,
    block: int = 1,
    order: str = "random",
    source: Optional[str] = None,
    overwrite: bool = False,
    **config: Any,
) -> str:
    """Adds a task made of the user's own rasters; returns its name.

    Every trainer, evaluation and CLI command then accepts ``task=name``; results record
    the name and :func:`describe` of the fields (count, shape, content hash, ``source``).

    Args:
        name: the task's name (not one of :data:`BUILTIN_TASKS`).
        fields: one raster (random windows of it), a 3-D stack or a list of 2-D rasters.
        block: raster cells per grid cell along each axis (``dataset_block``).
        order: ``"random"`` (each episode draws a raster) or ``"sequential"`` (an episode
            seeded with ``s`` takes raster ``s mod n``: episode ``i`` of
            :func:`deepig.evaluate` takes raster ``i``).
        source: where the rasters came from (a path, a URL, a survey name).
        overwrite: replace an earlier registration of the same name.
        **config: other config fields of the task (``rows``, ``cols``, ``nt``, ...).

    Raises:
        ValueError: a bad name or rasters the environment would refuse (the message
            names the problem: NaN cells, a raster smaller than the grid needs, ...).
    """
    if not isinstance(name, str):
        raise TypeError(f"name must be a str, got {type(name).__name__}")
    if not name.strip() or name != name.strip():
        raise ValueError(f"name: a non-empty task name without surrounding spaces, got {name!r}")
    reserved = {"generator", "dataset", "dataset_block", "dataset_order"} & set(config)
    if reserved:
        raise TypeError(
            f"register_task: {', '.join(sorted(reserved))} come from fields, block and order; "
            "they cannot be given as config"
        )
    if name in BUILTIN_TASKS:
        raise ValueError(f"name: {name!r} is a built-in task; choose another name")
    if name in TASKS and not overwrite:
        raise ValueError(f"name: task {name!r} is already registered (pass overwrite=True)")
    stack = _as_stack(fields)
    for i, a in enumerate(stack):
        n_bad = int((~np.isfinite(a)).sum())
        if n_bad:
            raise ValueError(
                f"fields[{i}]: {n_bad} of {a.size} cells are NaN or inf; cut the raster "
                "with deepig.datasets.cut_fields (it leaves out windows with nodata)"
            )
    frozen = np.stack(stack) if len({a.shape for a in stack}) == 1 else stack
    if isinstance(frozen, np.ndarray):
        frozen = np.ascontiguousarray(frozen)
        frozen.setflags(write=False)
    fields_ = {
        "generator": "dataset",
        "dataset": frozen,
        "dataset_block": block,
        "dataset_order": order,
        **config,
    }
    make_config(**fields_)  # the environment's own checks, before anything is registered
    TASKS[name] = fields_
    if source is not None:
        SOURCES[name] = str(source)
    else:
        SOURCES.pop(name, None)
    return name


def unregister_task(name: str) -> None:
    """Removes a task added by :func:`register_task` (ValueError for a built-in one)."""
    if not isinstance(name, str):
        raise TypeError(f"name must be a str, got {type(name).__name__}")
    if name in BUILTIN_TASKS:
        raise ValueError(f"name: {name!r} is a built-in task")
    if name not in TASKS:
        raise ValueError(f"name: no registered task {name!r}")
    del TASKS[name]
    SOURCES.pop(name, None)


def dataset_record(config: Any, task: Optional[str] = None) -> Optional[dict[str, Any]]:
    """:func:`describe` of a config's rasters with the task's source, order and block;
    None when the config does not use the dataset generator."""
    if getattr(config, "generator", None) != "dataset" or config.dataset is None:
        return None
    out = describe(config.dataset, SOURCES.get(task) if task else None)
    out["order"] = config.dataset_order
    out["block"] = int(config.dataset_block)
    return out

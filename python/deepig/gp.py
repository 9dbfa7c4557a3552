"""Gaussian processes over DeepIG grids (MB-DeepIG, the GP baselines, paper Fig. 7c).

The model (behaviour spec, section Field P and estimate): a zero-mean GP over the grid
cells with the squared-exponential kernel ``k(a, b) = sigma_f**2 * exp(-|a - b|**2 /
(2 * lengthscale**2))``, distances in cells between (row, col), and Gaussian measurement
noise ``sigma_n``. Every measurement is its own noisy observation, so measuring a cell
twice counts twice (its noise variance halves).

- :class:`GP` is one grid's posterior, conditioned incrementally (one rank-one Cholesky
  extension per measurement, O(m * cells)); ``mean`` and ``variance`` (latent field, no
  noise) are available after every :meth:`GP.add`.
- :func:`fit` learns ``(lengthscale, sigma_f, sigma_n)`` by maximising the log marginal
  likelihood summed over fully observed fields (the spec: "on fully observed sample
  fields of that task, fresh seeds, never the evaluation seeds"; :func:`deepig.config.fit_task`
  does exactly that from the task's own generator).
- :func:`log_marginal_likelihood` and :func:`grid_log_marginal_likelihood` return the
  LML and its analytic gradient with respect to ``(log lengthscale, log sigma_f,
  log sigma_n)``.

Posterior entropy (paper Fig. 7c, "the posterior entropy, as calculated with the GP
model, that remains about the process"): :meth:`GP.entropy` is the sum over cells of the
marginal differential entropies ``0.5 * log(2 pi e var)`` of the latent field, in nats.
We chose the sum of marginals over the joint entropy ``0.5 * log det(2 pi e Sigma)``
because the joint one is dominated by ``log det`` of the prior covariance of the whole
grid, which for an SE kernel is numerically singular (on 32x32 with lengthscale 3 its
smallest eigenvalues are below 1e-15 relative): any plotted value would depend on an
arbitrary jitter, while the sum of marginals is exact, always finite, additive over
cells like the NRMSE, and is the usual "map entropy" of grid-based exploration. The
exact *reduction* of the joint entropy is available as :meth:`GP.mutual_information`
(``I(f; y) = 0.5 * log det(I + K_AA / sigma_n**2)``), so the joint posterior entropy is
``H_prior - gp.mutual_information()`` for whoever fixes ``H_prior``.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

from deepig import _core
from deepig._checks import check_bool, check_float, check_int, check_seed

#: First seed of the sample fields :func:`deepig.config.fit_task` draws by default: far
#: from the small seeds evaluations use, so hyperparameters are never learned on
#: evaluation episodes.
DEFAULT_FIT_SEED = 2**62

Bounds = Optional[tuple[float, float]]
CellLike = Union[int, Sequence[int]]


class Hyperparameters(NamedTuple):
    """SE-kernel GP hyperparameters: lengthscale (cells), sigma_f, sigma_n."""

    lengthscale: float
    sigma_f: float
    sigma_n: float


#: Limits of :class:`GP` (the C++ GridGp's, docs/semantics.md "Valid ranges").
MAX_CELLS = 65536
MAX_MEASUREMENT = 1e12


def _cell(cell: Any) -> Any:
    """A cell as an int index or an (int, int) pair; TypeError for anything else
    (strings included: ``"12"`` is not the cell (1, 2))."""
    if isinstance(cell, (bool, np.bool_)):
        raise TypeError(f"cell must be a row-major index or a (row, col) pair, got {cell!r}")
    if isinstance(cell, (int, np.integer)):
        return int(cell)
    if isinstance(cell, (tuple, list, np.ndarray)) and len(cell) == 2:
        r, c = cell[0], cell[1]
        ok = all(
            isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) for v in (r, c)
        )
        if ok:
            return (int(r), int(c))
    raise TypeError(
        f"cell must be a row-major index or a (row, col) pair of ints, got "
        f"{type(cell).__name__} ({cell!r})"
    )


def _check_hyperparameters(
    lengthscale: Any, sigma_f: Any, sigma_n: Any
) -> tuple[float, float, float]:
    """The SE kernel's hyperparameters in their valid ranges (docs/semantics.md):
    lengthscale in [1e-3, 1e6] cells, sigma_f and sigma_n in [1e-9, 1e9]."""
    return (
        check_float("lengthscale", lengthscale, 1e-3, 1e6),
        check_float("sigma_f", sigma_f, 1e-9, 1e9),
        check_float("sigma_n", sigma_n, 1e-9, 1e9),
    )


class GP:
    """A zero-mean SE-kernel GP over one ``rows x cols`` grid with fixed hyperparameters.

    Cells are row-major indices ``row * cols + col`` or ``(row, col)`` pairs.
    """

    def __init__(
        self,
        rows: int,
        cols: int,
        lengthscale: float,
        sigma_f: float,
        sigma_n: float,
        capacity: int = 0,
    ) -> None:
        """``capacity``: measurements to allocate for up front (grows on demand).

        Valid ranges (docs/semantics.md): ``rows * cols <= 65536`` cells, lengthscale in
        [1e-3, 1e6] cells, sigma_f and sigma_n in [1e-9, 1e9], capacity in [0, 16384].
        """
        rows = check_int("rows", rows, 1, MAX_CELLS)
        cols = check_int("cols", cols, 1, MAX_CELLS)
        if rows * cols > MAX_CELLS:
            raise ValueError(f"rows * cols must be <= {MAX_CELLS} cells, got {rows * cols}")
        lengthscale, sigma_f, sigma_n = _check_hyperparameters(lengthscale, sigma_f, sigma_n)
        capacity = check_int("capacity", capacity, 0, 16384)
        self._gp = _core.GridGp(rows, cols, lengthscale, sigma_f, sigma_n, capacity)

    def _on_grid(self, cell: Any, name: str = "cell") -> Any:
        """:func:`_cell`, and on this grid (ValueError naming ``name`` otherwise)."""
        c = _cell(cell)
        rows, cols = self.shape
        inside = (
            0 <= c[0] < rows and 0 <= c[1] < cols if isinstance(c, tuple) else 0 <= c < rows * cols
        )
        if not inside:
            raise ValueError(f"{name} {cell!r} is off the {rows}x{cols} grid")
        return c

    @property
    def core(self) -> _core.GridGp:
        """The underlying C++ object."""
        return self._gp

    @property
    def hyperparameters(self) -> Hyperparameters:
        """The fixed ``(lengthscale, sigma_f, sigma_n)``."""
        g = self._gp
        return Hyperparameters(g.lengthscale, g.sigma_f, g.sigma_n)

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        return (self._gp.rows, self._gp.cols)

    @property
    def num_measurements(self) -> int:
        """Measurements conditioned on so far (repeats included)."""
        return self._gp.num_measurements

    @property
    def cells(self) -> np.ndarray:
        """Row-major cell of every measurement, in the order added."""
        return self._gp.cells

    @property
    def values(self) -> np.ndarray:
        """Every measured value, in the order added."""
        return self._gp.values

    @property
    def mean(self) -> np.ndarray:
        """Posterior mean of the field at every cell, ``(rows, cols)``."""
        return self._gp.mean

    @property
    def variance(self) -> np.ndarray:
        """Posterior variance of the latent field (no noise) at every cell."""
        return self._gp.variance

    def reset(self) -> None:
        """Drops every measurement (back to the prior)."""
        self._gp.reset()

    def add(self, cell: CellLike, z: float) -> None:
        """Conditions on one measurement ``z`` of ``cell`` (``|z| <= 1e12``)."""
        self._gp.add(self._on_grid(cell), check_float("z", z, -MAX_MEASUREMENT, MAX_MEASUREMENT))

    def add_many(self, cells: Sequence[CellLike], values: npt.ArrayLike) -> None:
        """Adds measurements one by one (each is a separate noisy observation)."""
        if isinstance(cells, (str, bytes)) or not hasattr(cells, "__len__"):
            raise TypeError(f"cells must be a sequence of cells, got {type(cells).__name__}")
        try:
            values = np.asarray(values, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise TypeError("values must be an array of numbers") from None
        if len(cells) != values.size:
            raise ValueError(f"{len(cells)} cells but {values.size} values")
        # Every cell and value is checked before the first is added: all or nothing.
        checked = [self._on_grid(c, f"cells[{i}]") for i, c in enumerate(cells)]
        for i, z in enumerate(values):
            check_float(f"values[{i}]", z, -MAX_MEASUREMENT, MAX_MEASUREMENT)
        for cell, z in zip(checked, values):
            self._gp.add(cell, float(z))

    def covariance(self, a: CellLike, b: CellLike) -> float:
        """Posterior covariance of the latent field at two cells."""
        return self._gp.covariance(self._on_grid(a, "a"), self._on_grid(b, "b"))

    def covariance_row(self, cell: CellLike) -> np.ndarray:
        """Posterior covariance of ``cell`` with every cell, ``(rows, cols)``."""
        return self._gp.covariance_row(self._on_grid(cell))

    def mean_if_added(self, cell: CellLike, z: float) -> np.ndarray:
        """The posterior mean if one more measurement were added (state unchanged)."""
        return self._gp.mean_if_added(
            self._on_grid(cell), check_float("z", z, -MAX_MEASUREMENT, MAX_MEASUREMENT)
        )

    def entropy(self) -> float:
        """Posterior differential entropy (nats): sum of the cells' marginal entropies."""
        return self._gp.entropy()

    def mutual_information(self) -> float:
        """``I(f; y)``: exact reduction of the joint entropy of the field so far (nats)."""
        return self._gp.mutual_information()

    def log_marginal_likelihood(self) -> float:
        """``log p(y)`` of the measurements so far (0 with none)."""
        return self._gp.log_marginal_likelihood()

    def cholesky(self) -> np.ndarray:
        """The Cholesky factor of ``K_AA + sigma_n**2 I`` (m x m, lower)."""
        return self._gp.cholesky()


def log_marginal_likelihood(
    points: npt.ArrayLike,
    values: npt.ArrayLike,
    lengthscale: float,
    sigma_f: float,
    sigma_n: float,
) -> tuple[float, np.ndarray]:
    """Dense LML of ``values`` (m,) at ``points`` (m, 2) and its gradient.

    The gradient is with respect to ``(log lengthscale, log sigma_f, log sigma_n)``.
    """
    return _core.gp_log_marginal_likelihood(points, values, lengthscale, sigma_f, sigma_n)


def grid_log_marginal_likelihood(
    fields: Any, lengthscale: float, sigma_f: float, sigma_n: float
) -> tuple[float, np.ndarray]:
    """LML summed over fully observed fields and its gradient (Kronecker fast path).

    Hyperparameters in the ranges of :class:`GP` (lengthscale in [1e-3, 1e6], sigma_f and
    sigma_n in [1e-9, 1e9]); the fields as for :func:`fit`.
    """
    lengthscale, sigma_f, sigma_n = _check_hyperparameters(lengthscale, sigma_f, sigma_n)
    return _core.gp_grid_log_marginal_likelihood(fields, lengthscale, sigma_f, sigma_n)


def fit(
    fields: Any,
    *,
    lengthscale_bounds: Bounds = None,
    sigma_f_bounds: Bounds = None,
    sigma_n_bounds: Bounds = None,
    max_iterations: int = 200,
    tolerance: float = 1e-9,
    full_output: bool = False,
) -> Union[Hyperparameters, tuple[Hyperparameters, dict[str, Any]]]:
    """Learns ``(lengthscale, sigma_f, sigma_n)`` from fully observed fields.

    ``fields``: a 2-D array, a 3-D stack or a list of 2-D arrays, all one shape. The
    summed log marginal likelihood is maximised by multi-start L-BFGS in log space
    within bounds; the defaults, with ``s`` the root mean square of all values, are
    lengthscale in [0.1, 4 * max(rows, cols)] cells, sigma_f in [0.01 s, 100 s],
    sigma_n in [0.001 s, 10 s]. Raises ``ValueError`` for no fields, NaN or inf, fields
    of different shapes, a constant field, or bad bounds. With ``full_output`` also
    returns a dict with ``log_likelihood``, ``converged``, ``iterations``,
    ``evaluations`` and ``start_log_likelihoods``.
    """
    if isinstance(fields, (list, tuple)) and len(fields) == 0:
        raise ValueError("GP fit needs at least one field, got none")
    max_iterations = check_int("max_iterations", max_iterations, 1, 100_000)
    tolerance = check_float("tolerance", tolerance, 0.0, 1.0, lo_open=True)
    full_output = check_bool("full_output", full_output)
    try:
        values = (
            np.concatenate([np.asarray(f, dtype=np.float64).ravel() for f in fields])
            if (isinstance(fields, (list, tuple)))
            else np.asarray(fields, dtype=np.float64).ravel()
        )
    except (TypeError, ValueError):
        raise TypeError("fields must be a 2-D array, a 3-D stack or a list of 2-D arrays") from None
    scale = 1.0
    if values.size and np.isfinite(values).all():
        if np.abs(values).max() > MAX_MEASUREMENT:
            raise ValueError(f"fields: values must be within +-{MAX_MEASUREMENT:g} to be fitted")
        rms = float(np.sqrt(np.mean(values**2)))
        # The SE kernel is scale-equivariant: fields far from unit size are fitted at unit
        # size and sigma_f, sigma_n scaled back (bit-identical behaviour inside the band).
        if rms > 0 and not 1e-3 <= rms <= 1e3:
            scale = rms
    if scale != 1.0:
        fields = (
            [np.asarray(f, dtype=np.float64) / scale for f in fields]
            if isinstance(fields, (list, tuple))
            else np.asarray(fields, dtype=np.float64) / scale
        )
        sigma_f_bounds = _scaled(sigma_f_bounds, scale)
        sigma_n_bounds = _scaled(sigma_n_bounds, scale)
    info = _core.gp_fit(
        fields,
        lengthscale_bounds,
        sigma_f_bounds,
        sigma_n_bounds,
        int(max_iterations),
        float(tolerance),
    )
    if scale != 1.0:  # log p(y) of the original values: minus log(scale) per value
        shift = values.size * math.log(scale)
        info["log_likelihood"] -= shift
        info["start_log_likelihoods"] = [v - shift for v in info["start_log_likelihoods"]]
        info["sigma_f"] *= scale
        info["sigma_n"] *= scale
    hyper = Hyperparameters(info.pop("lengthscale"), info.pop("sigma_f"), info.pop("sigma_n"))
    return (hyper, info) if full_output else hyper


def _scaled(bounds: Bounds, scale: float) -> Bounds:
    return None if bounds is None else (bounds[0] / scale, bounds[1] / scale)


def sample_config_fields(config: _core.Config, num_fields: int, seed: int) -> np.ndarray:
    """``num_fields`` fields from ``config``'s own generator, ``(F, rows, cols)``: field i
    is the one an episode reset with ``seed + i`` would map (datasets included)."""
    num_fields = check_int("num_fields", num_fields, 1, 100_000)
    seed = check_seed("seed", seed)
    if seed + num_fields - 1 > 2**64 - 1:
        raise ValueError("seed + num_fields - 1 must be <= 2**64 - 1")
    world = _core.World(config)
    out = []
    for i in range(int(num_fields)):
        world.reset(seed + i)
        out.append(world.field)
    return np.stack(out)

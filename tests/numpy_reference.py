"""Plain-NumPy reference implementation of the DeepIG multi-robot environment.

This module is an independent golden reference for the C++ environment (see
``shared/spec/environment.md``, sections World, Field P and estimate, Reward and
Observation). It favours clarity over speed, but is written with ordinary NumPy
vectorisation over cells and pixels so that it can also serve as the
"straightforward NumPy" baseline in benchmarks.

Semantics fixed here (where the spec leaves details open):

* Actions: 0 = up (row-1), 1 = left (col-1), 2 = down (row+1), 3 = right (col+1).
  A move off the grid leaves that robot where it is. Moves are simultaneous.
* Every measurement counts towards the estimate: the estimate of a cell is the
  mean of all its measurements so far (repeats and same-step duplicates
  included); unmeasured cells hold ``phi``.
* NRMSE ``e = sqrt(sum((est - P)^2) / sum((phi - P)^2))``, and ``0.0`` when the
  denominator is zero.
* Individual reward of robot m: ``clip(e_{t-1} - e_t^(m), 0, 1)`` where
  ``e_t^(m)`` uses all measurements up to t-1 plus only robot m's measurement
  at t. Team reward: ``clip(e_{t-1} - e_t, 0, 1)`` for every robot. A colliding
  robot gets -collision_penalty (default 1.0) in both modes.
* Observation pixels come from a 256-entry lookup table (OpenCV VIRIDIS
  converted to gray, divided by 255); robots are black bars drawn on top.

Only NumPy is used by the environment; OpenCV (``cv2``) is used solely to
build the lookup table in :func:`viridis_gray_lut`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ACTION_DELTAS", "ReferenceEnv", "nrmse", "viridis_gray_lut"]

#: (d_row, d_col) for actions 0 = up, 1 = left, 2 = down, 3 = right.
ACTION_DELTAS: np.ndarray = np.array([[-1, 0], [0, -1], [1, 0], [0, 1]], dtype=np.int64)

_LUT_CACHE: np.ndarray | None = None


def viridis_gray_lut() -> np.ndarray:
    """Return the 256-entry float32 gray lookup table of OpenCV's VIRIDIS map.

    Entry ``q`` is the ``COLOR_BGR2GRAY`` value of colour ``q`` under
    ``COLORMAP_VIRIDIS``, divided by 255 in float32. The table is built once
    and cached; a fresh copy is returned on every call.

    Returns:
        Array of shape (256,), dtype float32, values in [0, 1].
    """
    global _LUT_CACHE
    if _LUT_CACHE is None:
        import cv2  # imported lazily: only needed to build this table

        ramp = np.arange(256, dtype=np.uint8).reshape(256, 1)
        colours = cv2.applyColorMap(ramp, cv2.COLORMAP_VIRIDIS)
        gray = cv2.cvtColor(colours, cv2.COLOR_BGR2GRAY).reshape(256)
        _LUT_CACHE = gray.astype(np.float32) / np.float32(255.0)
    return _LUT_CACHE.copy()


def nrmse(estimate: np.ndarray, field: np.ndarray, phi: float) -> float:
    """Normalised RMSE of an estimate against the true field.

    ``e = sqrt(sum((estimate - field)^2) / sum((phi - field)^2))``, so the
    all-``phi`` estimate scores 1 and a perfect estimate 0. Returns 0.0 when
    ``sum((phi - field)^2) == 0``.

    Args:
        estimate: Estimated field, any shape matching ``field``.
        field: True field P.
        phi: Initial (uninformed) estimate value.

    Returns:
        The NRMSE as a Python float.
    """
    estimate = np.asarray(estimate, dtype=np.float64)
    field = np.asarray(field, dtype=np.float64)
    denominator = float(np.sum((phi - field) ** 2))
    if denominator == 0.0:
        return 0.0
    numerator = float(np.sum((estimate - field) ** 2))
    return float(np.sqrt(numerator / denominator))


def _cell_pixel_edges(cells: int, pixels: int) -> np.ndarray:
    """Pixel edges of each cell along one axis: cell i spans [e[i], e[i+1]).

    Edges are ``floor(i * pixels / cells)`` for i = 0..cells (integer arithmetic).
    """
    return np.arange(cells + 1, dtype=np.int64) * pixels // cells


class ReferenceEnv:
    """Reference multi-robot information-gathering environment (plain NumPy).

    Args:
        rows: Number of grid rows.
        cols: Number of grid columns.
        num_robots: Number of robots N.
        nt: Episode length in steps; ``step`` reports truncation at step ``nt``.
        delta: Cell size (scales distances for the collision test).
        eta: Collision distance: robots collide iff ``delta * dist <= eta``.
        phi: Initial estimate of every cell.
        reward_mode: ``"individual"`` or ``"team"``.
        obs_height: Observation height H in pixels (``>= rows``).
        obs_width: Observation width W in pixels (``>= cols``).
        render: ``"measurements"`` (unmeasured cells blank) or ``"estimate"``
            (every cell drawn from its estimate).
        view: ``"global"`` (the paper's picture) or ``"egocentric"`` (a
            (2 rows - 1) x (2 cols - 1) cell canvas centred on the observer, cells beyond
            the grid black).
        others: ``"alike"`` (every other robot a centred vertical bar) or
            ``"ranked"`` (a robot with a higher index than the observer has its bar at
            the right edge of its cell).
        auc_weighted_reward: multiply step t's non-collision reward by
            ``(nt - t + 1) / nt``.
        collision_penalty: a colliding robot's reward is ``-collision_penalty``.
    """

    def __init__(
        self,
        rows: int,
        cols: int,
        num_robots: int,
        nt: int = 140,
        delta: float = 1.0,
        eta: float = 0.0,
        phi: float = -0.5,
        reward_mode: str = "individual",
        obs_height: int = 42,
        obs_width: int = 42,
        render: str = "measurements",
        view: str = "global",
        others: str = "alike",
        auc_weighted_reward: bool = False,
        collision_penalty: float = 1.0,
    ) -> None:
        if rows < 1 or cols < 1:
            raise ValueError("rows and cols must be >= 1")
        if num_robots < 1:
            raise ValueError("num_robots must be >= 1")
        if nt < 1:
            raise ValueError("nt must be >= 1")
        if reward_mode not in ("individual", "team"):
            raise ValueError(f"unknown reward_mode {reward_mode!r}")
        if render not in ("measurements", "estimate"):
            raise ValueError(f"unknown render {render!r}")
        if obs_height < rows or obs_width < cols:
            raise ValueError("obs_height/obs_width must be >= rows/cols")
        if view not in ("global", "egocentric"):
            raise ValueError(f"unknown view {view!r}")
        if others not in ("alike", "ranked"):
            raise ValueError(f"unknown others {others!r}")

        self.rows = int(rows)
        self.cols = int(cols)
        self.num_robots = int(num_robots)
        self.nt = int(nt)
        self.delta = float(delta)
        self.eta = float(eta)
        self.phi = float(phi)
        self.reward_mode = reward_mode
        self.obs_height = int(obs_height)
        self.obs_width = int(obs_width)
        self.render = render
        self.view = view
        self.others = others
        self.auc_weighted_reward = bool(auc_weighted_reward)
        self.collision_penalty = float(collision_penalty)

        self._lut = viridis_gray_lut()
        # Pixel extent of every cell row / column, and the cell index of every
        # pixel row / column (each pixel belongs to exactly one cell).
        self._row_edges = _cell_pixel_edges(self.rows, self.obs_height)
        self._col_edges = _cell_pixel_edges(self.cols, self.obs_width)
        self._pixel_row_cell = np.repeat(np.arange(self.rows), np.diff(self._row_edges))
        self._pixel_col_cell = np.repeat(np.arange(self.cols), np.diff(self._col_edges))
        if view == "egocentric":
            # The canvas's cells take the place of the grid's in the pixel mapping.
            vr, vc = 2 * self.rows - 1, 2 * self.cols - 1
            self._row_edges = _cell_pixel_edges(vr, self.obs_height)
            self._col_edges = _cell_pixel_edges(vc, self.obs_width)
            self._pixel_row_cell = np.repeat(np.arange(vr), np.diff(self._row_edges))
            self._pixel_col_cell = np.repeat(np.arange(vc), np.diff(self._col_edges))

        self._field: np.ndarray | None = None
        self._positions = np.zeros((self.num_robots, 2), dtype=np.int64)
        self._sums = np.zeros((self.rows, self.cols), dtype=np.float64)
        self._counts = np.zeros((self.rows, self.cols), dtype=np.int64)
        self._t = 0
        self._nrmse = 1.0

    # ------------------------------------------------------------------ state

    @property
    def positions(self) -> np.ndarray:
        """(N, 2) int array of robot (row, col) cells (a copy)."""
        return self._positions.copy()

    @property
    def estimate(self) -> np.ndarray:
        """(rows, cols) float64 estimate P~: mean of measurements, phi if none."""
        return self._estimate_from(self._sums, self._counts)

    @property
    def counts(self) -> np.ndarray:
        """(rows, cols) int array: number of measurements of each cell (a copy)."""
        return self._counts.copy()

    @property
    def t(self) -> int:
        """Number of steps taken since the last reset."""
        return self._t

    # ---------------------------------------------------------------- helpers

    def _estimate_from(self, sums: np.ndarray, counts: np.ndarray) -> np.ndarray:
        """Estimate from per-cell measurement sums and counts."""
        estimate = np.full((self.rows, self.cols), self.phi, dtype=np.float64)
        measured = counts > 0
        estimate[measured] = sums[measured] / counts[measured]
        return estimate

    def _nrmse_from(self, sums: np.ndarray, counts: np.ndarray) -> float:
        """NRMSE of the estimate given by ``sums`` and ``counts``."""
        assert self._field is not None
        return nrmse(self._estimate_from(sums, counts), self._field, self.phi)

    def _inside(self, cells: np.ndarray) -> np.ndarray:
        """(K,) bool: which of the (K, 2) (row, col) cells lie inside the grid."""
        rows_ok = (cells[:, 0] >= 0) & (cells[:, 0] < self.rows)
        cols_ok = (cells[:, 1] >= 0) & (cells[:, 1] < self.cols)
        return rows_ok & cols_ok

    def _measure_all(self, z: np.ndarray) -> None:
        """Add measurement ``z[m]`` at robot m's cell for every robot."""
        rr, cc = self._positions[:, 0], self._positions[:, 1]
        np.add.at(self._sums, (rr, cc), z)
        np.add.at(self._counts, (rr, cc), 1)

    def _measurement_values(self, z: np.ndarray | None) -> np.ndarray:
        """Measurement values at the current positions: ``z`` or the field."""
        assert self._field is not None
        if z is None:
            return self._field[self._positions[:, 0], self._positions[:, 1]].copy()
        values = np.asarray(z, dtype=np.float64).reshape(-1)
        if values.shape != (self.num_robots,):
            raise ValueError(f"z must have {self.num_robots} values, got shape {np.shape(z)}")
        return values

    def _collisions(self) -> np.ndarray:
        """(N,) bool: robot m is within ``eta`` of some other robot."""
        diff = (self._positions[:, None, :] - self._positions[None, :, :]).astype(np.float64)
        distance = np.sqrt(np.sum(diff**2, axis=-1))
        close = self.delta * distance <= self.eta
        np.fill_diagonal(close, False)
        return close.any(axis=1)

    def _quantise(self, values: np.ndarray, lo: float, hi: float) -> np.ndarray:
        """Map values to LUT gray levels after min-max normalisation to [0, 1]."""
        if hi == lo:
            v = np.full(values.shape, 0.5, dtype=np.float64)
        else:
            v = (values - lo) / (hi - lo)
        q = np.clip(np.floor(v * 255.0 + 0.5), 0, 255).astype(np.int64)
        return self._lut[q]

    def _cell_image(self) -> np.ndarray:
        """(rows, cols) float32 value of every cell before robots are drawn."""
        estimate = self.estimate
        if self.render == "estimate":
            return self._quantise(estimate, float(estimate.min()), float(estimate.max()))
        image = np.ones((self.rows, self.cols), dtype=np.float32)
        measured = self._counts > 0
        if measured.any():
            values = estimate[measured]
            image[measured] = self._quantise(values, float(values.min()), float(values.max()))
        return image

    def _egocentric_observations(self, cells: np.ndarray) -> np.ndarray:
        """(N, 1, H, W): each robot's canvas, its own cell at the centre."""
        obs = np.empty((self.num_robots, 1, self.obs_height, self.obs_width), dtype=np.float32)
        for m in range(self.num_robots):
            canvas = np.zeros((2 * self.rows - 1, 2 * self.cols - 1), dtype=np.float32)
            r0 = self.rows - 1 - int(self._positions[m, 0])
            c0 = self.cols - 1 - int(self._positions[m, 1])
            canvas[r0 : r0 + self.rows, c0 : c0 + self.cols] = cells
            image = canvas[self._pixel_row_cell][:, self._pixel_col_cell].copy()
            for n in range(self.num_robots):
                if n != m:
                    cell = (r0 + int(self._positions[n, 0]), c0 + int(self._positions[n, 1]))
                    self._draw_bar(image, cell, observer=False, right=self._right(n, m))
            self._draw_bar(image, (self.rows - 1, self.cols - 1), observer=True)
            obs[m, 0] = image
        return obs

    def _observations(self) -> np.ndarray:
        """(N, 1, H, W) float32 observations of all robots."""
        cells = self._cell_image()
        if self.view == "egocentric":
            return self._egocentric_observations(cells)
        base = cells[self._pixel_row_cell][:, self._pixel_col_cell]
        obs = np.empty((self.num_robots, 1, self.obs_height, self.obs_width), dtype=np.float32)
        for m in range(self.num_robots):
            image = base.copy()
            for n in range(self.num_robots):
                if n != m:
                    self._draw_robot(image, n, observer=False, right=self._right(n, m))
            self._draw_robot(image, m, observer=True)
            obs[m, 0] = image
        return obs

    def _right(self, n: int, m: int) -> bool:
        """Whether robot n's bar in robot m's image sits at the right of its cell."""
        return self.others == "ranked" and n > m

    def _draw_robot(self, image: np.ndarray, n: int, observer: bool, right: bool = False) -> None:
        """Draw robot n in black: horizontal bar if observer, else vertical bar."""
        cell = (int(self._positions[n, 0]), int(self._positions[n, 1]))
        self._draw_bar(image, cell, observer, right)

    def _draw_bar(
        self, image: np.ndarray, cell: tuple[int, int], observer: bool, right: bool = False
    ) -> None:
        """A black bar in image cell ``cell`` (horizontal for the observer; a vertical
        bar at the cell's right edge instead of its centre with ``right``)."""
        r, c = cell
        y0, y1 = int(self._row_edges[r]), int(self._row_edges[r + 1])
        x0, x1 = int(self._col_edges[c]), int(self._col_edges[c + 1])
        ch, cw = y1 - y0, x1 - x0
        if observer:
            bh = (ch + 1) // 2  # ceil(ch / 2)
            top = y0 + (ch - bh) // 2
            image[top : top + bh, x0:x1] = 0.0
        else:
            bw = (cw + 1) // 2  # ceil(cw / 2)
            left = x1 - bw if right else x0 + (cw - bw) // 2
            image[y0:y1, left : left + bw] = 0.0

    # -------------------------------------------------------------------- API

    def reset(
        self, field: np.ndarray, starts: np.ndarray, z: np.ndarray | None = None
    ) -> np.ndarray:
        """Start an episode on ``field`` with robots at ``starts``.

        Every robot measures its start cell (the exact field value) at t = 0.

        Args:
            field: (rows, cols) true field P (converted to float64, copied).
            starts: (N, 2) int array of distinct (row, col) start cells.

        Returns:
            Observations, (N, 1, H, W) float32.
        """
        field = np.array(field, dtype=np.float64)
        if field.shape != (self.rows, self.cols):
            raise ValueError(f"field must have shape {(self.rows, self.cols)}, got {field.shape}")
        if not np.all(np.isfinite(field)):
            raise ValueError("field must be finite")
        starts_arr = np.asarray(starts)
        if starts_arr.shape != (self.num_robots, 2):
            raise ValueError(
                f"starts must have shape {(self.num_robots, 2)}, got {starts_arr.shape}"
            )
        if not np.issubdtype(starts_arr.dtype, np.integer):
            raise ValueError("starts must be integers")
        starts_arr = starts_arr.astype(np.int64)
        if not self._inside(starts_arr).all():
            raise ValueError("start cells must lie inside the grid")
        if len(np.unique(starts_arr, axis=0)) != self.num_robots:
            raise ValueError("start cells must be distinct")

        self._field = field
        self._positions = starts_arr.copy()
        self._sums = np.zeros((self.rows, self.cols), dtype=np.float64)
        self._counts = np.zeros((self.rows, self.cols), dtype=np.int64)
        self._t = 0
        self._measure_all(self._measurement_values(z))
        self._nrmse = self._nrmse_from(self._sums, self._counts)
        return self._observations()

    def step(
        self, actions: np.ndarray, z: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray, bool]:
        """Move all robots simultaneously, then let every robot measure.

        Args:
            actions: (N,) ints in {0: up, 1: left, 2: down, 3: right}.
            z: Optional (N,) measurement values (e.g. noisy); defaults to the
                exact field values at the robots' new cells.

        Returns:
            ``(obs, rewards, nrmse, collided, truncated)``: observations
            (N, 1, H, W) float32, rewards (N,) float64, NRMSE after all of this
            step's measurements, collided (N,) bool, and whether ``t == nt``.

        Raises:
            RuntimeError: if called before ``reset`` or after truncation.
            ValueError: on malformed actions or ``z``.
        """
        if self._field is None:
            raise RuntimeError("step() called before reset()")
        if self._t >= self.nt:
            raise RuntimeError("step() called after the episode was truncated")
        acts = np.asarray(actions).reshape(-1)
        if acts.shape != (self.num_robots,):
            raise ValueError(
                f"actions must have {self.num_robots} entries, got shape {np.shape(actions)}"
            )
        if not np.issubdtype(acts.dtype, np.integer) or np.any((acts < 0) | (acts > 3)):
            raise ValueError("actions must be integers in 0..3")

        # Simultaneous moves; a move off the grid leaves the robot in place.
        target = self._positions + ACTION_DELTAS[acts]
        inside = self._inside(target)
        self._positions = np.where(inside[:, None], target, self._positions)
        self._t += 1

        values = self._measurement_values(z)
        collided = self._collisions()
        e_prev = self._nrmse

        # Individual NRMSE e_t^(m): measurements up to t-1 plus only robot m's.
        e_individual = np.empty(self.num_robots, dtype=np.float64)
        if self.reward_mode == "individual":
            for m in range(self.num_robots):
                r, c = self._positions[m]
                sums = self._sums.copy()
                counts = self._counts.copy()
                sums[r, c] += values[m]
                counts[r, c] += 1
                e_individual[m] = self._nrmse_from(sums, counts)

        self._measure_all(values)
        e_t = self._nrmse_from(self._sums, self._counts)
        self._nrmse = e_t

        if self.reward_mode == "individual":
            gains = e_prev - e_individual
        else:
            gains = np.full(self.num_robots, e_prev - e_t, dtype=np.float64)
        rewards = np.clip(gains, 0.0, 1.0)
        if self.auc_weighted_reward:
            rewards *= (self.nt - self._t + 1) / self.nt  # self._t is this step, 1..nt
        rewards[collided] = -self.collision_penalty

        truncated = self._t >= self.nt
        return self._observations(), rewards, float(e_t), collided, bool(truncated)

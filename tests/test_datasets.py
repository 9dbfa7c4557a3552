"""Users' own fields (docs/datasets.md): raster files, fixed field-per-episode
evaluation, user-named tasks, what results record, and the bugs a new user hit."""

from __future__ import annotations

import json
import subprocess
import sys

import deepig
import numpy as np
import pytest
from deepig import datasets, planners

rasterio = pytest.importorskip("rasterio")
xr = pytest.importorskip("xarray")


def _stack(n: int, seed: int = 0, side: int = 10) -> np.ndarray:
    """n distinct smooth fields (a random plane plus a bump each)."""
    rng = np.random.default_rng(seed)
    r, c = np.mgrid[0:side, 0:side]
    out = []
    for _ in range(n):
        a, b, r0, c0 = rng.uniform(-1, 1), rng.uniform(-1, 1), *rng.uniform(0, side, 2)
        out.append(a * r + b * c + 5 * np.exp(-((r - r0) ** 2 + (c - c0) ** 2) / 8))
    return np.stack(out)


@pytest.fixture
def task():
    """A registered task of 12 fixed 10 x 10 fields, removed afterwards."""
    name = datasets.register_task("test_fields", _stack(12), order="sequential", source="unit")
    yield name
    datasets.unregister_task(name)


def _geotiff(path, data, nodata=None, bands=1):
    from affine import Affine

    with rasterio.open(
        path,
        "w",
        driver="GTiff",
        height=data.shape[-2],
        width=data.shape[-1],
        count=bands,
        dtype="float32",
        crs="EPSG:32614",
        transform=Affine(30.0, 0.0, 500000.0, 0.0, -30.0, 3700000.0),  # 30 m UTM cells
        nodata=nodata,
    ) as dst:
        for b in range(bands):
            dst.write((data + 100 * b).astype(np.float32), b + 1)


# --- the bug reports -------------------------------------------------------------------


def test_reused_planner_sees_each_dataset():
    """A Planner reused on a second dataset scores that dataset, as a fresh one does."""
    a, b = _stack(20, seed=1), _stack(20, seed=2)
    reused = planners.make("meander")
    kw = dict(task="boxes", generator="dataset", episodes=40, num_threads=2)
    first = deepig.evaluate({"m": reused}, dataset=a, **kw)["m"].auc_mean
    second = deepig.evaluate({"m": reused}, dataset=b, **kw)["m"].auc_mean
    fresh = deepig.evaluate({"m": planners.make("meander")}, dataset=b, **kw)["m"].auc_mean
    assert second == fresh
    assert first != second
    # The GP planners' fitted hyperparameters follow the dataset too.
    gp = planners.make("gp_entropy", fit_fields=4)
    ha = gp.hyperparameters(generator="dataset", dataset=a)
    hb = gp.hyperparameters(generator="dataset", dataset=b)
    assert ha != hb


def test_policy_evaluate_defaults_to_its_own_task():
    pol = deepig.pretrained("gaussian")
    assert pol.metadata["task"] == "gaussian"
    own = pol.evaluate(episodes=30)
    gaussian = pol.evaluate(episodes=30, task="gaussian")
    boxes = pol.evaluate(episodes=30, task="boxes")
    assert np.array_equal(own["auc"], gaussian["auc"])
    assert not np.array_equal(own["auc"], boxes["auc"])


def test_policy_of_an_unregistered_task_says_so():
    pol = deepig.pretrained("boxes")
    pol.metadata = {**pol.metadata, "task": "nowhere"}
    with pytest.raises(ValueError, match="not registered"):
        pol.evaluate(episodes=2)


def test_vec_env_estimate_is_the_gp_mean_with_the_gp_estimator():
    v = deepig.VecEnv(num_envs=2, estimator="gp")
    v.reset(seed=3)
    v.step(np.full((2, 1), 2, dtype=np.int64))
    w = deepig.World(v.config)
    w.reset(4)  # world 1 of the VecEnv
    w.step(np.array([2]))
    np.testing.assert_allclose(v.core.world_estimate(1), w.estimate)
    np.testing.assert_allclose(v.core.world_measured_means(1), w.measured_means)
    assert not np.allclose(w.estimate, w.measured_means)


# --- fixed fields, user tasks, records -------------------------------------------------


def test_sequential_order_episode_i_takes_field_i(task):
    ev = deepig.evaluate(["meander"], task=task, episodes=24, num_threads=2)
    assert ev.task == task
    assert ev.seed == 0
    assert ev.field_index.tolist() == [i % 12 for i in range(24)]
    # Each episode's field is the min-max scaled raster i: check against a World.
    w = deepig.World(deepig.make_config(**datasets.task_fields(task)))
    for i in (0, 5, 11):
        w.reset(i)
        raw = _stack(12)[i]
        expect = 4.0 * (raw - raw.min()) / (raw.max() - raw.min())
        np.testing.assert_allclose(w.field, expect, atol=1e-12)
    # Cycling: the second pass has the first pass's fields (other start cells).
    for i in (0, 7):
        w.reset(i)
        first = w.field
        w.reset(i + 12)
        np.testing.assert_array_equal(w.field, first)


def test_random_order_draws_with_replacement_and_vec_env_follows_the_order():
    stack = _stack(6)
    ev = deepig.evaluate(
        ["random"], generator="dataset", dataset=stack, episodes=60, num_threads=2, seed=5
    )
    assert ev.seed == 5
    counts = np.bincount(ev.field_index, minlength=6)
    assert counts.sum() == 60 and len(counts) == 6
    assert not (counts == 10).all()  # drawn, not cycled (chance ~1e-4... of equal counts)
    v = deepig.VecEnv(
        num_envs=4, generator="dataset", dataset=stack, dataset_order="sequential", seed=0
    )
    v.reset(seed=10)
    for i in range(4):  # world i was reset with seed 10 + i
        w = deepig.World(v.config)
        w.reset(10 + i)
        assert w.field_index == (10 + i) % 6
        np.testing.assert_array_equal(v.field(i), w.field)


def test_a_sequential_vec_env_takes_the_rasters_in_turn():
    """World i starts on raster (seed + i) mod n and, at each autoreset, moves on by the
    batch size: the batch's episodes take the rasters in turn, none twice per round."""
    stack = _stack(6)
    scaled = [4.0 * (r - r.min()) / (r.max() - r.min()) for r in stack]
    v = deepig.VecEnv(
        num_envs=3, generator="dataset", dataset=stack, dataset_order="sequential", nt=2
    )
    v.reset(seed=0)
    seen = []
    for _ in range(2):  # two episodes per world
        for i in range(3):
            seen.append(next(k for k in range(6) if np.allclose(v.field(i), scaled[k])))
        for _ in range(2):
            v.step(np.zeros((3, 1), dtype=np.int64))
    assert seen == [0, 1, 2, 3, 4, 5]


def test_dataset_order_is_validated():
    with pytest.raises(ValueError, match="dataset_order"):
        deepig.make_config(generator="dataset", dataset=_stack(2), dataset_order="shuffled")


def test_results_record_the_dataset(task, tmp_path):
    ev = deepig.evaluate(["meander"], task=task, episodes=12, num_threads=2)
    rec = ev.dataset
    assert rec["rasters"] == 12 and rec["shape"] == [10, 10]
    assert rec["source"] == "unit" and rec["order"] == "sequential" and rec["block"] == 1
    assert rec["sha256"] == datasets.fingerprint(_stack(12))
    assert rec["sha256"] != datasets.fingerprint(_stack(12, seed=9))
    back = deepig.Evaluation.load(ev.save(tmp_path / "ev.json"))
    assert back.dataset == rec and back.task == task
    np.testing.assert_array_equal(back.field_index, ev.field_index)
    # A trainer's metadata (and so its checkpoints and config.json) records it too.
    tr = deepig.Trainer(
        task=task, agent_steps=200, progress=False, preset="paper", out=tmp_path / "run"
    )
    assert tr.metadata["dataset"]["sha256"] == rec["sha256"]
    tr.train()
    saved = json.loads((tmp_path / "run" / "config.json").read_text())
    assert saved["task"] == task and saved["dataset"]["source"] == "unit"
    pol = deepig.Policy.load(tmp_path / "run" / "checkpoint.ckpt")
    assert pol.evaluate(episodes=3)["auc"].shape == (3,)  # its own (registered) task


def test_register_task_refuses_bad_input():
    with pytest.raises(ValueError, match="built-in"):
        datasets.register_task("boxes", _stack(2))
    with pytest.raises(ValueError, match="2-D raster or a 3-D stack"):
        datasets.register_task("x", np.arange(10.0))
    with pytest.raises(ValueError, match="empty"):
        datasets.register_task("x", np.zeros((0, 10, 10)))
    with pytest.raises(ValueError, match="NaN"):
        datasets.register_task("x", np.full((10, 10), np.nan))
    with pytest.raises(ValueError, match="smaller than"):
        datasets.register_task("x", np.zeros((5, 5)))
    with pytest.raises(ValueError, match="dataset_order"):
        datasets.register_task("x", _stack(2), order="shuffled")
    with pytest.raises(TypeError):
        datasets.register_task("x", "fields.tif")
    assert "x" not in datasets.TASKS
    name = datasets.register_task("x", _stack(2))
    with pytest.raises(ValueError, match="already registered"):
        datasets.register_task("x", _stack(3))
    datasets.unregister_task(name)


# --- files -----------------------------------------------------------------------------


def test_load_geotiff_band_window_and_nodata(tmp_path):
    data = np.arange(30 * 40, dtype=np.float64).reshape(30, 40)
    path = tmp_path / "dem.tif"
    _geotiff(path, data, bands=2)
    np.testing.assert_array_equal(datasets.load_raster(path), data)
    np.testing.assert_array_equal(datasets.load_raster(path, band=2), data + 100)
    np.testing.assert_array_equal(
        datasets.load_raster(path, window=(5, 6, 10, 20)), data[5:15, 6:26]
    )
    with pytest.raises(ValueError, match="bands 1..2"):
        datasets.load_raster(path, band=3)
    with pytest.raises(ValueError, match="does not lie inside"):
        datasets.load_raster(path, window=(0, 0, 31, 10))
    holes = data.copy()
    holes[2, 3] = holes[20, 30] = -9999.0
    _geotiff(tmp_path / "holes.tif", holes, nodata=-9999.0)
    with pytest.raises(ValueError, match=r"holes.tif: 2 of 1200 cells are nodata"):
        datasets.load_raster(tmp_path / "holes.tif")
    masked = datasets.load_raster(tmp_path / "holes.tif", nodata="nan")
    assert np.isnan(masked).sum() == 2 and np.isnan(masked[2, 3])
    fields = datasets.cut_fields(masked, 10, 10)  # 3 x 4 windows, 2 touch nodata
    assert fields.shape == (10, 10, 10)
    assert np.isfinite(fields).all()
    _geotiff(tmp_path / "void.tif", np.full((12, 12), -9999.0), nodata=-9999.0)
    with pytest.raises(ValueError, match="every one of its 144 cells"):
        datasets.load_raster(tmp_path / "void.tif", nodata="nan")


def test_load_netcdf_variable_layers_and_fill_value(tmp_path):
    grid = np.arange(2 * 12 * 15, dtype=np.float64).reshape(2, 12, 15)
    grid[1, 4, 5] = np.nan
    ds = xr.Dataset(
        {
            "mag": (("time", "y", "x"), grid),
            "gas": (("y", "x"), grid[0] * 2),
            "station": (("s",), np.arange(3.0)),
        }
    )
    path = tmp_path / "survey.nc"
    ds.to_netcdf(path, engine="netcdf4", encoding={"mag": {"_FillValue": -1.0}})
    with pytest.raises(ValueError, match="holds 2 gridded variables"):
        datasets.load_raster(path)
    np.testing.assert_array_equal(datasets.load_raster(path, variable="gas"), grid[0] * 2)
    np.testing.assert_array_equal(datasets.load_raster(path, variable="mag"), grid[0])
    with pytest.raises(ValueError, match="1 of 180 cells"):
        datasets.load_raster(path, variable="mag", band=2)
    layer = datasets.load_raster(path, variable="mag", band=2, nodata="nan")
    assert np.isnan(layer[4, 5])
    with pytest.raises(ValueError, match="no variable 'wind'"):
        datasets.load_raster(path, variable="wind")
    with pytest.raises(ValueError, match="2-D layers"):
        datasets.load_raster(path, variable="mag", band=3)


def test_load_raster_refuses_what_is_not_a_raster(tmp_path):
    text = tmp_path / "notes.tif"
    text.write_text("not a raster")
    with pytest.raises(ValueError, match="notes.tif: not a raster"):
        datasets.load_raster(text)
    nc = tmp_path / "notes.nc"
    nc.write_text("not netcdf")
    with pytest.raises(ValueError, match="notes.nc: not a netCDF"):
        datasets.load_raster(nc)
    with pytest.raises(ValueError, match="no such file"):
        datasets.load_raster(tmp_path / "missing.tif")
    with pytest.raises(ValueError, match="a directory"):
        datasets.load_raster(tmp_path)
    np.save(tmp_path / "line.npy", np.arange(5.0))
    with pytest.raises(ValueError, match="expected a 2-D raster"):
        datasets.load_raster(tmp_path / "line.npy")
    with pytest.raises(ValueError, match="nodata"):
        datasets.load_raster(tmp_path / "line.npy", nodata="zero")


def test_cut_fields_windows_and_errors():
    r = np.arange(25 * 35, dtype=np.float64).reshape(25, 35)
    f = datasets.cut_fields(r, 5, 5, block=2)  # 10 x 10 windows: 2 x 3 of them
    assert f.shape == (6, 10, 10)
    np.testing.assert_array_equal(f[4], r[10:20, 10:20])
    assert datasets.cut_fields(r, 5, 5, block=2, stride=5).shape == (4 * 6, 10, 10)
    with pytest.raises(ValueError, match="larger than the 25 x 35 raster"):
        datasets.cut_fields(r, 10, 10, block=3)
    with pytest.raises(ValueError, match="2-D array"):
        datasets.cut_fields(np.arange(9.0), 3, 3)
    with pytest.raises(ValueError, match="touches a nodata"):
        datasets.cut_fields(np.full((20, 20), np.nan), 10, 10)


def test_cli_train_and_evaluate_on_a_geotiff(tmp_path):
    rng = np.random.default_rng(4)
    data = np.cumsum(np.cumsum(rng.normal(size=(40, 40)), 0), 1)
    path = tmp_path / "field.tif"
    _geotiff(path, data)
    cmd = [sys.executable, "-m", "deepig.cli"]
    run = tmp_path / "run"
    out = subprocess.run(
        cmd
        + ["train", "--dataset", str(path), "--agent-steps", "300", "--out", str(run)]
        + ["--preset", "paper", "--eval-episodes", "2"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "task 'field': 1 field(s)" in out
    assert json.loads((run / "config.json").read_text())["task"] == "field"
    res = tmp_path / "res"
    out = subprocess.run(
        cmd
        + ["evaluate", "--dataset", str(path), "--methods", "meander", str(run / "checkpoint.ckpt")]
        + ["--out", str(res), "--threads", "2"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    assert "16 field(s)" in out  # 40 x 40 cut into 10 x 10 fields
    ev = deepig.Evaluation.load(res / "evaluation.json")
    assert ev.task == "field" and ev.episodes == 16
    assert ev.field_index.tolist() == list(range(16))
    assert ev.dataset["source"] == str(path)

"""Bad input never crashes, hangs or returns garbage (docs/semantics.md, "Valid ranges"):
one test per class of fault an outside fuzzing found, each with the reported example."""

from __future__ import annotations

import struct
import subprocess
import sys
import time

import deepig
import numpy as np
import pytest
from deepig import gp


def _fnv1a(data: bytes) -> int:
    h = 0xCBF29CE484222325
    for b in data:
        h = ((h ^ b) * 0x100000001B3) & 0xFFFFFFFFFFFFFFFF
    return h


def test_gp_size_overflow_is_refused_not_a_segfault():
    # Run in a subprocess: a regression would kill the interpreter, not raise.
    code = (
        "import deepig\n"
        "try:\n"
        "    deepig._core.GridGp(65536, 65537, 1.0, 1.0, 0.1, 0).add(0, 0.0)\n"
        "except ValueError as e:\n"
        "    print('refused:', e)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "larger than the limit of 65536 cells" in out.stdout
    with pytest.raises(ValueError, match=r"cols must be in \[1, 65536\]"):
        gp.GP(65536, 65537, 1.0, 1.0, 0.1)
    with pytest.raises(ValueError, match="rows \\* cols must be <= 65536"):
        gp.GP(300, 300, 1.0, 1.0, 0.1)
    with pytest.raises(ValueError, match=r"capacity must be in \[0, 16384\]"):
        gp.GP(4, 4, 1.0, 1.0, 0.1, capacity=10**9)


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: deepig.make_config(rows=1000, cols=21, obs_height=1000, estimator="gp"), "4096"),
        (
            lambda: deepig.make_config(
                rows=60, cols=60, obs_height=60, obs_width=60, estimator="gp", nt=-3
            ),
            "nt",
        ),
        (lambda: deepig.evaluate(["random"], episodes=2**64, seed=0), "episodes"),
        (
            lambda: gp.fit(
                np.random.default_rng(0).uniform(size=(2, 4, 4)), tolerance=float("nan")
            ),
            "tolerance",
        ),
        (lambda: gp.fit(np.zeros((2, 4, 4)) + 1, max_iterations=10**9), "max_iterations"),
        (lambda: deepig.VecEnv(num_envs=10**6), "num_envs: 1000000 environments .* GB"),
        (lambda: deepig.make_config(nt=2**30), r"nt.*\[1, 1000000\]"),
        (lambda: deepig.make_config(boxes_max=10**6), "boxes_max"),
    ],
)
def test_would_be_hangs_fail_fast(call, match):
    start = time.perf_counter()
    with pytest.raises(ValueError, match=match):
        call()
    assert time.perf_counter() - start < 5.0  # a bound, not a benchmark: a hang is minutes


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(phi=1e300), "phi"),
        (dict(amplitude=1e160), "amplitude"),
        (dict(noise_std=1e300), "noise_std"),
        (dict(delta=1e300), "delta"),
        (dict(generator="dataset", dataset=np.full((10, 10), 1e308)), "dataset"),
        (
            dict(estimator="gp", est_lengthscale=1e-200, est_sigma_f=1, est_sigma_n=0.1),
            "est_lengthscale",
        ),
    ],
)
def test_extreme_finite_config_values_are_refused(kwargs, field):
    with pytest.raises(ValueError, match=f"'{field}'"):
        deepig.make_config(**kwargs)


def test_values_at_the_limits_stay_finite():
    """At the documented limits rewards stay in [-1, 1] and the NRMSE finite."""
    env = deepig.VecEnv(num_envs=2, phi=-1e6, amplitude=1e6, noise_std=1e6, seed=1)
    env.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(30):
        _, r, _, _, info = env.step(rng.integers(0, 4, size=(2, 1)))
        assert np.isfinite(r).all() and (np.abs(r) <= 1).all()
        assert np.isfinite(info["nrmse"]).all()
    for scale in (1e-320, 1e300):  # subnormal and huge rasters scale to [0, A]
        w = deepig.World(
            deepig.make_config(generator="dataset", dataset=rng.uniform(size=(10, 10)) * scale)
        )
        w.reset(0)
        assert np.isfinite(w.field).all() and w.field.max() == pytest.approx(4.0)


def test_gp_extreme_hyperparameters_and_measurements_are_refused():
    with pytest.raises(ValueError, match="lengthscale"):
        gp.GP(5, 5, 1e-200, 1, 0.1)
    with pytest.raises(ValueError, match="sigma_f"):
        gp.GP(5, 5, 1, 1e-300, 0.1)
    g = gp.GP(5, 5, 1, 1, 0.1)
    with pytest.raises(ValueError, match="z must be finite"):
        g.add(0, 1e300)
    with pytest.raises(ValueError, match="GP measurement"):
        g.core.add(0, 1e300)  # the C++ object refuses it too
    g.add(0, 1e12)  # the limit itself is fine
    assert np.isfinite(g.mean).all() and np.isfinite(g.log_marginal_likelihood())
    assert np.isfinite(gp.GP(5, 5, 1e-3, 1e-9, 1e-9).entropy())


def test_checkpoints_with_non_finite_parameters_are_refused(tmp_path):
    pol = deepig.pretrained("boxes")
    bad = pol.params.copy()
    bad[7] = np.nan
    with pytest.raises(ValueError, match="NaN or inf"):
        deepig._core.save_policy_checkpoint(str(tmp_path / "x.ckpt"), bad, 42, 42, "")
    with pytest.raises(ValueError, match="params holds 1 value"):
        deepig.Policy(bad, 42, 42, {})
    # A file with a NaN written into it and its checksum recomputed.
    path = pol.save(tmp_path / "good.ckpt")
    data = bytearray(path.read_bytes())
    needle = pol.params[:4].astype(np.float32).tobytes()
    at = bytes(data).find(needle)
    assert at > 0
    data[at : at + 4] = struct.pack("<f", float("inf"))
    data[-8:] = struct.pack("<Q", _fnv1a(bytes(data[:-8])))
    (tmp_path / "inf.ckpt").write_bytes(bytes(data))
    with pytest.raises(ValueError, match="1 NaN or inf parameter"):
        deepig.Policy.load(tmp_path / "inf.ckpt")


def test_policy_act_checks_its_inputs():
    pol = deepig.pretrained("boxes")
    obs = np.zeros((2, 1, 42, 42), np.float32)
    state = pol.initial_state(2)
    with pytest.raises(ValueError, match="observations holds"):
        pol.act(np.full_like(obs, np.nan), state)
    with pytest.raises(ValueError, match="h holds 512"):
        pol.act(obs, (state[0] + np.float32(1e30), state[1]))
    c = state[1].copy()
    c[1, 0] = np.inf
    with pytest.raises(ValueError, match="c holds 1"):
        pol.act(obs, (state[0], c))
    with pytest.raises(TypeError, match="greedy must be a bool"):
        pol.act(obs, state, greedy="yes")
    actions, _ = pol.act(obs, state, greedy=np.bool_(True))
    assert actions.shape == (2,)


@pytest.mark.parametrize(
    "call, exc, match",
    [
        (lambda: deepig.make_config(rows=2**31), ValueError, "'rows': must be a 32-bit"),
        (lambda: deepig.make_config(seed=-1), ValueError, r"'seed'.*\[0, 2\*\*64 - 1\]"),
        (lambda: deepig.VecEnv(num_envs=2**40), ValueError, r"num_envs must be in \[1, "),
        (lambda: deepig.VecEnv(num_envs=None), TypeError, "num_envs must be an integer"),
        (lambda: deepig.VecEnv(num_envs=2, autoreset="no"), TypeError, "autoreset must be a bool"),
        (
            lambda: deepig.evaluate(["random"], episodes=2, num_threads=2**31),
            ValueError,
            "num_threads",
        ),
        (lambda: deepig.evaluate(None), TypeError, "methods: expected a list"),
        (lambda: gp.GP(4, 4, 1.0, 1.0, "1"), TypeError, "sigma_n must be a real number"),
        (lambda: gp.GP(4, 4, 1, 1, 0.1).add(0, None), TypeError, "z must be a real number"),
        (lambda: gp.GP(4, 4, 1, 1, 0.1).add("12", 0.5), TypeError, "cell must be"),
        (lambda: gp.GP(4, 4, 1, 1, 0.1).add((1.5, 2), 0.5), TypeError, "cell must be"),
        (lambda: deepig.Policy.load("/"), ValueError, "is a directory"),
        (lambda: deepig._core.load_checkpoint("/"), ValueError, "it is a directory"),
        (lambda: deepig.World(None), TypeError, "config must be a deepig.Config"),
        (lambda: deepig.render_rgb(None), TypeError, "world must be a deepig.World"),
        (lambda: deepig.write_video(None, None), TypeError, "path must be a str"),
        (lambda: deepig.write_video("x.gif", None), TypeError, "frames must be a list"),
        (lambda: deepig.nn_param_specs("x"), TypeError, "in_height must be an int"),
        (
            lambda: deepig.World(deepig.make_config()).reset_to(None, None),
            TypeError,
            "starts must be",
        ),
        (lambda: deepig.Policy.load("/tmp", seed=-1), ValueError, r"seed must be in \[0"),
        (
            lambda: deepig.pretrained("boxes").act(np.zeros((1, 1, 42, 42), np.float32), None),
            TypeError,
            "state must be an",
        ),
        (lambda: deepig.pretrained("boxes").evaluate(episodes=-1), ValueError, "episodes"),
        (lambda: deepig.planners.make("oracle", depth=2**40), ValueError, "depth"),
        (lambda: deepig.planners.make("random").evaluate([-1]), ValueError, r"seeds\[0\]"),
        (lambda: deepig.Trainer(agent_steps=2**70), ValueError, "agent_steps"),
        (lambda: deepig.Trainer(agent_steps=10, preset=[]), TypeError, "preset must be"),
        (lambda: deepig.datasets.unregister_task([]), TypeError, "name must be a str"),
        (lambda: deepig.datasets.load_raster(None), TypeError, "path must be"),
        (lambda: deepig.Evaluation.load("/"), ValueError, "a directory"),
        (lambda: deepig.make_config(phi=10**400), ValueError, "beyond the float range"),
        (lambda: deepig.gp.GP(3, 3, 1, 1, 0.1).add_many(None, None), TypeError, "cells must"),
    ],
)
def test_unclear_errors_now_name_the_parameter(call, exc, match):
    with pytest.raises(exc, match=match):
        call()


@pytest.mark.parametrize(
    "metadata, match",
    [
        ("[]", "not an object"),
        ("1", "not an object"),
        ("null", "not an object"),
        ('{"env": 5}', "'env' must be an object"),
    ],
)
def test_checkpoint_metadata_must_be_an_object(tmp_path, metadata, match):
    pol = deepig.pretrained("boxes")
    path = tmp_path / "m.ckpt"
    deepig._core.save_policy_checkpoint(str(path), pol.params, 42, 42, metadata)
    with pytest.raises(ValueError, match=match):
        deepig.Policy.load(path)


def test_non_utf8_metadata_is_a_clear_error(tmp_path):
    pol = deepig.pretrained("boxes")
    path = tmp_path / "u.ckpt"
    deepig._core.save_policy_checkpoint(
        str(path), pol.params, 42, 42, "\udcff".encode("utf-8", "surrogateescape").decode("latin-1")
    )
    data = bytearray(path.read_bytes())
    at = bytes(data).find(b"\xc3\xbf")  # latin-1 'ÿ' as UTF-8: make it a lone 0xff
    assert at > 0
    data[at : at + 2] = b"\xff\xff"
    data[-8:] = struct.pack("<Q", _fnv1a(bytes(data[:-8])))
    path.write_bytes(bytes(data))
    with pytest.raises(ValueError, match="metadata is not UTF-8"):
        deepig.Policy.load(path)


@pytest.mark.parametrize("dtype", [np.float16, np.longdouble, np.float32, np.int8, np.uint64])
def test_whole_float_actions_of_every_width_are_accepted(dtype):
    w = deepig.World(deepig.make_config(num_robots=2, seed=3))
    w.reset(3)
    ref = deepig.World(deepig.make_config(num_robots=2, seed=3))
    ref.reset(3)
    w.step(np.array([1, 2], dtype=dtype))
    ref.step(np.array([1, 2], dtype=np.int64))
    np.testing.assert_array_equal(w.positions, ref.positions)
    with pytest.raises((ValueError, TypeError)):
        w.step(np.array([0.5, 1], dtype=np.float16))

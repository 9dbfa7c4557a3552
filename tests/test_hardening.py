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


@pytest.mark.parametrize("field", ["scale_with_grid", "auc_weighted_reward"])
@pytest.mark.parametrize("value", [1, 0, 2**64, None, 0.5, "yes"])
def test_bool_config_fields_take_only_bools(field, value):
    with pytest.raises(TypeError, match=f"'{field}'.*expected bool"):
        deepig.make_config(**{field: value})
    assert getattr(deepig.make_config(**{field: np.bool_(True)}), field) is True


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
    with pytest.raises(ValueError, match="params contains NaN or inf"):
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


# --- Found by the fuzz groups of the adapters, plots, video, tune and the Ray trainer ----

SMALL = dict(rows=5, cols=5, nt=12, obs_height=10, obs_width=10)


def test_video_frames_are_checked_before_opencv(tmp_path):
    # An empty (0 x 0) frame reached OpenCV's cvtColor: a RuntimeError from its assertion.
    empty = [np.zeros((0, 0, 3), np.uint8)]
    with pytest.raises(ValueError, match=r"frames\[0\] is 0 x 0; H and W must be in \[1, 16384\]"):
        deepig._core.write_video(str(tmp_path / "a.avi"), empty, 8.0)
    # Floats were cast to uint8 silently (0.5 -> 0): a garbage video.
    with pytest.raises(ValueError, match=r"frames\[0\] must be an \(H, W, 3\) uint8 array"):
        deepig._core.write_video(str(tmp_path / "a.avi"), [np.full((8, 8, 3), 0.5)], 8.0)
    from deepig import video

    with pytest.raises(ValueError, match="frames is empty"):
        video.save_video([], tmp_path / "a.avi")
    with pytest.raises(TypeError, match="frames must be a list"):
        video.save_gif(5, tmp_path / "a.gif")
    with pytest.raises(ValueError, match=r"fps must be finite and in \[0.001, 1000\]"):
        video.save_gif([np.zeros((8, 8, 3), np.uint8)], tmp_path / "a.gif", fps=float("inf"))
    with pytest.raises(ValueError, match=r"path must end in \.gif"):
        video.save_gif([np.zeros((8, 8, 3), np.uint8)], tmp_path / "a.avi")


def test_plots_name_the_bad_argument(tmp_path):
    plots = pytest.importorskip("deepig.plots")
    pytest.importorskip("matplotlib")
    with pytest.raises(TypeError, match="curves must be a mapping"):
        plots.plot_learning_curves(None, tmp_path / "o.png")  # was AttributeError
    with pytest.raises(ValueError, match=r"curves\['a'\]: no learning-curve CSV at"):
        plots.plot_learning_curves({"a": tmp_path / "nope.csv"}, tmp_path / "o.png")
    (tmp_path / "junk.csv").write_text("garbage\n1,2\n")
    with pytest.raises(ValueError, match="is not a learning-curve CSV"):
        plots.plot_training_stats({"a": tmp_path / "junk.csv"}, tmp_path / "o.png")
    with pytest.raises(ValueError, match="x must be one of 'wall_seconds', 'env_steps'"):
        plots.plot_seed_spread({}, tmp_path / "o.png", x="steps")
    with pytest.raises(TypeError, match="evaluation must be a deepig.Evaluation"):
        plots.plot_nrmse("random", tmp_path / "o.png")
    ev = deepig.evaluate(["random"], episodes=2, seed=0, **SMALL)
    with pytest.raises(ValueError, match="methods: 'meander' is not a method"):
        plots.plot_nrmse(ev, tmp_path / "o.png", methods=["meander"])  # was KeyError
    with pytest.raises(ValueError, match="is a directory"):
        plots.plot_auc_bars(ev, tmp_path)
    with pytest.raises(ValueError, match="animation must end in"):
        plots.plot_episode("random", tmp_path / "e.png", animation=tmp_path / "a.txt", **SMALL)


def test_adapters_name_the_bad_argument():
    sb3 = pytest.importorskip("deepig.adapters.sb3")
    env = sb3.SB3VecEnv(num_envs=2, **SMALL)
    with pytest.raises(ValueError, match=r"seed must be in \[0, 18446744073709551614\]"):
        env.seed(2**64 - 1)  # environment 1 would get 2**64: was an OverflowError
    with pytest.raises(ValueError, match=r"indices\[\] must be in \[0, 1\]"):
        env.get_attr("config", [5])
    with pytest.raises(TypeError, match="indices must be None, a slot index or an iterable"):
        env.get_attr("config", 1.5)  # was "'float' object is not iterable"
    gym = pytest.importorskip("deepig.adapters.gym")
    with pytest.raises(ValueError, match=r"seed must be in \[0, 18446744073709551615\], got -1"):
        gym.DeepIGEnv(**SMALL).reset(seed=-1)  # was gymnasium.error.Error
    rllib = pytest.importorskip("deepig.adapters.rllib")
    with pytest.raises(TypeError, match="env_config must be None or a mapping"):
        rllib.make_env(5)  # was "'int' object is not iterable"
    with pytest.raises(TypeError, match="num_env_runners must be an integer"):
        rllib.ppo_config(num_env_runners="2")


def test_the_ray_trainer_checks_what_the_local_one_checks():
    from deepig.distributed import DistributedTrainer

    for kw, exc, match in [
        (dict(units=2**64), ValueError, r"units must be in \[1, 4096\]"),
        (dict(eval_interval=None), TypeError, "eval_interval must be a real number"),
        (dict(worker_cpus="x"), TypeError, "worker_cpus must be a real number"),
        (dict(progress="x"), TypeError, "progress must be True, False or a callable"),
        (dict(max_replacements=-1), ValueError, r"max_replacements must be in \[0,"),
        (dict(address=5), TypeError, "address must be None"),
        (dict(lr="x"), TypeError, "lr must be a real number"),
    ]:
        with pytest.raises(exc, match=match):
            DistributedTrainer(**{"agent_steps": 100, "progress": False, **SMALL, **kw})
    with pytest.raises(TypeError, match="progress must be True, False or a callable"):
        deepig.Trainer(agent_steps=100, progress="x", **SMALL)


def test_tune_checks_its_arguments_before_ray(tmp_path):
    from deepig import tune

    for kw, exc, match in [
        (dict(agent_steps=None), TypeError, "agent_steps must be an integer"),
        (dict(eval_episodes="x"), TypeError, "eval_episodes must be an integer"),
        (dict(grace_agent_steps=1000), ValueError, r"grace_agent_steps must be in \[1, 100\]"),
        (dict(seeds=5), TypeError, "seeds must be a list of ints"),
        (dict(scheduler="hyperband"), ValueError, "scheduler must be 'asha', 'fifo'"),
    ]:
        args = {"agent_steps": 100, "out": tmp_path, **SMALL, **kw}
        with pytest.raises(exc, match=match):
            tune.tune_trainer({"lr": 1e-4}, **args)
    with pytest.raises(TypeError, match="search_space must be a mapping"):
        tune.tune_trainer(None, agent_steps=100, out=tmp_path)
    with pytest.raises(TypeError, match="items: expected a 'KEY=VALUE' string"):
        tune.parse_assignments([1], grid=True)  # was AttributeError


def test_the_rest_of_the_public_api_names_the_bad_argument(tmp_path):
    from deepig import planners, shipped

    for call, exc, match in [
        (
            lambda: planners.run_episodes(planners.make("meander"), None),
            TypeError,
            "env must be a deepig.VecEnv",
        ),  # was AttributeError
        (
            lambda: planners.run_episodes("x", deepig.VecEnv(num_envs=1, **SMALL)),
            TypeError,
            "agent must be a planner",
        ),
        (lambda: deepig.pretrained("boxes", "x"), TypeError, "robots must be an integer"),
        (lambda: shipped.load_named(None), TypeError, "name must be a shipped agent's name"),
        (lambda: deepig.policy_to_torch("x"), TypeError, "policy must be a deepig.Policy"),
        (lambda: deepig.MethodResult.from_dict([]), TypeError, "d must be a mapping"),
        (lambda: deepig.MethodResult.from_dict({"auc": [1]}), ValueError, "not a MethodResult"),
        (
            lambda: deepig.parallel_env(**SMALL).action_space("robot_7"),
            ValueError,
            "agent must be one of robot_0",
        ),  # was KeyError
        (
            lambda: deepig.gp.grid_log_marginal_likelihood(np.ones((2, 4, 4)), None, 1.0, 0.1),
            TypeError,
            "lengthscale must be a real number",
        ),
        (
            lambda: deepig.read_learning_curve(tmp_path / "none.csv"),
            ValueError,
            "no learning-curve CSV at",
        ),  # was FileNotFoundError
    ]:
        with pytest.raises(exc, match=match):
            call()
    (tmp_path / "junk.csv").write_text("garbage\n1,2\n")
    with pytest.raises(ValueError, match="is not a learning-curve CSV"):
        deepig.read_learning_curve(tmp_path / "junk.csv")

"""Property-based tests of the public Python API (issue 20), run by tests/test_fuzz_api.py
in a subprocess (a crash then fails one test instead of killing pytest).

The contract every property asserts: valid input gives finite results in their
documented ranges; invalid input raises a clean TypeError or ValueError (MemoryError
only where documented) and leaves the object as it was; nothing crashes, and nothing
takes longer than the hypothesis deadline. Profiles: ``ci`` (a fixed small budget, what
``make test`` runs) and ``deep`` (``make fuzz``); pick with DEEPIG_FUZZ_PROFILE.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import deepig
import numpy as np
import pytest
from deepig import datasets, gp
from hypothesis import HealthCheck, Phase, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

# No "explain" phase: on a failure it re-runs the example for minutes (matplotlib's
# figures made one take 5 minutes), and the shrunk example is what a reader needs.
PHASES = [Phase.explicit, Phase.reuse, Phase.generate, Phase.target, Phase.shrink]
settings.register_profile(
    "ci",
    phases=PHASES,
    max_examples=40,
    deadline=5000,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile(
    "deep",
    phases=PHASES,
    max_examples=1500,
    deadline=10000,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
PROFILE = os.environ.get("DEEPIG_FUZZ_PROFILE", "ci")
settings.load_profile(PROFILE)


def _examples(ci: int) -> int:
    """A group's own example budget under the ci profile (slow groups: fewer, fast
    argument checks: more); the deep profile's 1500 for every group."""
    return ci if PROFILE == "ci" else 1500


CLEAN = (TypeError, ValueError)

# Fragments of messages that name neither the parameter nor its range: pybind11's and
# the C++ library's internals, and raw Python errors from deep inside a call.
RAW = (
    "incompatible function arguments",
    "incompatible constructor arguments",
    "Unable to cast",
    "std::",
    "basic_filebuf",
    "is not subscriptable",
    "has no len()",
    "object is not iterable",
    "unhashable type",
    "invalid literal",
    "expected int, got int",
    "has no attribute",
    "not supported between",
    "unsupported operand",
    "could not convert",
    "argument must be",
)


def _clean(e: BaseException) -> None:
    """The contract for a refused call: a TypeError/ValueError whose message is ours."""
    msg = str(e)
    assert msg, f"{type(e).__name__} without a message"
    for raw in RAW:
        assert raw not in msg, f"unclear {type(e).__name__}: {msg[:300]}"


# Values that are hard for a binding: huge and negative ints, non-finite and extreme
# floats, wrong types.
ints = st.one_of(
    st.integers(-3, 50),
    st.sampled_from([0, -1, 2**31 - 1, 2**31, 2**32, 2**63, 2**64, -(2**63) - 1, 10**6]),
)
floats = st.one_of(
    st.floats(-10, 10),
    st.sampled_from([0.0, -0.0, 1e-320, 1e-200, 1e300, -1e300, math.inf, -math.inf, math.nan]),
)
junk = st.one_of(st.none(), st.text(max_size=3), st.booleans(), st.lists(st.integers(), max_size=2))
anything = st.one_of(ints, floats, junk)

INT_FIELDS = [k for k, v in deepig.CONFIG_FIELDS.items() if type(v) is int]
FLOAT_FIELDS = [k for k, v in deepig.CONFIG_FIELDS.items() if type(v) is float]
BOOL_FIELDS = [k for k, v in deepig.CONFIG_FIELDS.items() if type(v) is bool]
STR_FIELDS = {
    "generator": ["boxes", "gaussian", "gp", "dataset", "plasma"],
    "estimator": ["mean", "gp", "oracle"],
    "reward_mode": ["individual", "team", "selfish"],
    "render": ["measurements", "estimate", "ascii"],
    "view": ["global", "egocentric", "third"],
    "others": ["alike", "ranked", "first"],
    "dataset_order": ["random", "sequential", "shuffled"],
}
# A small valid base so that accepted configs are cheap to run.
SMALL = dict(rows=5, cols=5, nt=12, obs_height=10, obs_width=10)


@st.composite
def config_kwargs(draw):
    """SMALL plus up to three fields set to generated (often invalid) values."""
    kw = dict(SMALL)
    for _ in range(draw(st.integers(0, 3))):
        field = draw(st.sampled_from(INT_FIELDS + FLOAT_FIELDS + BOOL_FIELDS + list(STR_FIELDS)))
        if field in STR_FIELDS:
            kw[field] = draw(st.one_of(st.sampled_from(STR_FIELDS[field]), junk))
        elif field in BOOL_FIELDS:
            kw[field] = draw(st.one_of(st.booleans(), ints, junk))
        elif field in INT_FIELDS:
            kw[field] = draw(st.one_of(ints, junk, floats))
        else:
            kw[field] = draw(st.one_of(floats, ints, junk))
    if kw.get("estimator") == "gp":  # fitting is slow: give the hyperparameters
        kw.update(est_lengthscale=2.0, est_sigma_f=1.0, est_sigma_n=0.1)
    if kw.get("generator") == "dataset":
        kw["dataset"] = draw(rasters())
    return kw


def rasters():
    return st.one_of(
        hnp.arrays(
            np.float64,
            st.sampled_from([(5, 5), (6, 7), (2, 5, 5), (3,), (0, 5, 5)]),
            elements=floats,
        ),
        st.none(),
        st.text(max_size=2),
    )


def _finite_episode(world_like) -> None:
    rng = np.random.default_rng(0)
    for _ in range(world_like.config.nt if hasattr(world_like, "config") else 5):
        world_like.step(rng.integers(0, 4, size=world_like.num_robots))
        r = np.asarray(world_like.rewards)
        low = (
            -max(1.0, world_like.config.collision_penalty) if hasattr(world_like, "config") else -1
        )
        assert np.isfinite(r).all() and (r >= low).all() and (r <= 1).all()
        assert math.isfinite(world_like.nrmse) and world_like.nrmse >= 0
        if world_like.truncated:
            break


@given(config_kwargs())
def test_make_config_and_world(kw):
    try:
        config = deepig.make_config(**kw)
    except CLEAN as e:
        _clean(e)
        return
    config.validate()
    world = deepig.World(config)
    world.reset(0)
    assert np.isfinite(world.field).all()
    _finite_episode(world)


@given(
    num_envs=anything, num_threads=st.one_of(st.none(), anything), autoreset=anything, seed=anything
)
def test_vec_env_constructor_and_reset(num_envs, num_threads, autoreset, seed):
    # A valid batch of a million small worlds is real work (seconds), not a hang: the
    # bound applies to what is refused. Valid sizes above 1000 are left out here.
    assume(not (type(num_envs) is int and 1000 < num_envs <= 2**31 - 1))
    try:
        env = deepig.VecEnv(
            num_envs=num_envs, num_threads=num_threads, autoreset=autoreset, **SMALL
        )
    except CLEAN as e:
        _clean(e)
        return
    assert env.num_envs == num_envs
    try:
        obs, _ = env.reset(seed=seed)
    except CLEAN as e:
        _clean(e)
        return
    assert np.isfinite(obs).all()


@st.composite
def actions(draw):
    """An actions argument: an array of some dtype and shape (values cast to it), or junk."""
    if draw(st.booleans()):
        return draw(junk)
    shape = draw(st.sampled_from([(2, 2), (2,), (4,), (2, 2, 1), ()]))
    values = draw(
        hnp.arrays(np.float64, shape, elements=st.one_of(st.integers(-2, 6), st.floats(-2, 6)))
    )
    dtype = draw(
        st.sampled_from(
            [
                np.int8,
                np.int64,
                np.uint8,
                np.float16,
                np.float32,
                np.float64,
                np.bool_,
                np.complex64,
            ]
        )
    )
    with np.errstate(invalid="ignore"):
        return values.astype(dtype)


@given(actions())
def test_vec_env_step_is_clean_and_atomic(a):
    env = deepig.VecEnv(num_envs=2, num_robots=2, seed=1, **SMALL)
    env.reset(seed=1)
    before = np.array(env.core.positions)
    try:
        _, rewards, _, _, info = env.step(a)
    except CLEAN as e:
        _clean(e)
        np.testing.assert_array_equal(env.core.positions, before)
        return
    assert np.isfinite(rewards).all() and (np.abs(rewards) <= 1).all()
    assert np.isfinite(info["nrmse"]).all()


cells = st.one_of(
    ints, st.tuples(ints, ints), st.text(max_size=2), st.none(), floats, st.tuples(floats, ints)
)


@given(
    rows=ints,
    cols=ints,
    ls=anything,
    sf=anything,
    sn=anything,
    capacity=anything,
    adds=st.lists(st.tuples(cells, anything), max_size=4),
)
def test_gp(rows, cols, ls, sf, sn, capacity, adds):
    try:
        g = gp.GP(rows, cols, ls, sf, sn, capacity)
    except CLEAN as e:
        _clean(e)
        return
    for cell, z in adds:
        m = g.num_measurements
        try:
            g.add(cell, z)
        except CLEAN as e:
            _clean(e)
            assert g.num_measurements == m
    assert np.isfinite(g.mean).all() and np.isfinite(g.variance).all()
    assert (g.variance >= -1e-9).all()
    assert math.isfinite(g.entropy()) and math.isfinite(g.log_marginal_likelihood())


@given(
    fields=st.one_of(
        hnp.arrays(
            np.float64,
            st.sampled_from([(2, 4, 4), (4, 4), (1, 3, 5), (0, 4, 4), (4,)]),
            elements=floats,
        ),
        junk,
    ),
    max_iterations=anything,
    tolerance=anything,
)
def test_gp_fit(fields, max_iterations, tolerance):
    try:
        h = gp.fit(fields, max_iterations=max_iterations, tolerance=tolerance)
    except CLEAN as e:
        _clean(e)
        return
    assert all(math.isfinite(v) and v > 0 for v in h)


POLICY = deepig.pretrained("boxes")


@given(
    obs=hnp.arrays(
        np.float32,
        st.sampled_from([(1, 1, 42, 42), (2, 1, 42, 42), (1, 42, 42), (1, 1, 41, 42)]),
        elements=st.one_of(st.floats(0, 1, width=32), st.sampled_from([np.nan, np.inf, 1e30])),
    ),
    h_scale=st.sampled_from([0.0, 1.0, 1e7, np.nan]),
    greedy=anything,
)
def test_policy_act(obs, h_scale, greedy):
    lead = obs.shape[:-3] if obs.ndim >= 3 else (1,)
    h, c = POLICY.initial_state(*lead)
    h = h + np.float32(h_scale)
    try:
        actions, (h2, c2) = POLICY.act(obs, (h, c), greedy=greedy)
    except CLEAN as e:
        _clean(e)
        return
    assert ((actions >= 0) & (actions < 4)).all()
    assert np.isfinite(h2).all() and np.isfinite(c2).all()


@given(
    cut=st.integers(0, 4000),
    flip=st.integers(0, 4000),
    byte=st.integers(0, 255),
    metadata=st.one_of(st.text(max_size=20), st.sampled_from(["[]", "null", '{"env": 1}'])),
)
def test_policy_load_of_damaged_files(cut, flip, byte, metadata):
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "p.ckpt"
        deepig._core.save_policy_checkpoint(str(path), POLICY.params, 42, 42, metadata)
        data = bytearray(path.read_bytes())
        data[flip % len(data)] = byte
        path.write_bytes(bytes(data[: len(data) - cut]))
        try:
            pol = deepig.Policy.load(path)
        except CLEAN as e:
            _clean(e)
            return
        assert np.isfinite(pol.params).all()
        assert isinstance(pol.metadata, dict)


@given(
    episodes=anything,
    seed=anything,
    num_threads=st.one_of(st.none(), anything),
    greedy=anything,
    methods=st.one_of(st.just(["random"]), st.just({"m": "meander"}), junk, st.just(["nope"])),
)
def test_evaluate(episodes, seed, num_threads, greedy, methods):
    if isinstance(episodes, int) and not isinstance(episodes, bool) and 0 < episodes:
        episodes = min(episodes, 3)  # valid counts stay cheap
    try:
        ev = deepig.evaluate(
            methods, episodes=episodes, seed=seed, num_threads=num_threads, greedy=greedy, **SMALL
        )
    except CLEAN as e:
        _clean(e)
        return
    for m in ev:
        assert np.isfinite(m.auc).all() and (m.auc >= 0).all()


@given(raster=rasters(), rows=ints, block=ints, stride=st.one_of(st.none(), ints))
def test_cut_fields_and_register_task(raster, rows, block, stride):
    try:
        fields = datasets.cut_fields(raster, rows, rows, block, stride)
    except CLEAN as e:
        _clean(e)
        return
    assert np.isfinite(fields).all()
    try:
        name = datasets.register_task(
            "fuzz_task",
            fields,
            block=block,
            overwrite=True,
            rows=rows,
            cols=rows,
            obs_height=max(42, rows),
            obs_width=max(42, rows),
        )
    except CLEAN as e:
        _clean(e)
        return
    try:
        w = deepig.World(deepig.make_config(**datasets.task_fields(name)))
        w.reset(0)
        assert np.isfinite(w.field).all()
    finally:
        datasets.unregister_task(name)


@given(
    data=st.binary(max_size=64),
    suffix=st.sampled_from([".tif", ".nc", ".npy", ".npz", ".asc"]),
    band=anything,
    window=st.one_of(st.none(), st.tuples(ints, ints, ints, ints), junk),
)
def test_load_raster_of_junk_files(data, suffix, band, window):
    pytest.importorskip("rasterio")
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / f"f{suffix}"
        path.write_bytes(data)
        try:
            r = datasets.load_raster(path, band=band, window=window)
        except CLEAN + (ImportError,) as e:
            _clean(e)
            return
        assert r.ndim == 2 and np.isfinite(r).all()


@given(kw=config_kwargs(), seed=anything, acts=actions())
def test_parallel_env(kw, seed, acts):
    try:
        env = deepig.parallel_env(**kw)
    except CLEAN as e:
        _clean(e)
        return
    try:
        obs, _ = env.reset(seed=seed)
    except CLEAN as e:
        _clean(e)
        return
    for o in obs.values():
        assert np.isfinite(o).all()
    try:
        step = {a: acts[i] if np.ndim(acts) else acts for i, a in enumerate(env.agents)}
    except (IndexError, TypeError):
        step = {a: acts for a in env.agents}
    try:
        _, rewards, _, _, _ = env.step(step)
    except CLEAN as e:
        _clean(e)
        return
    low = -max(1.0, float(kw.get("collision_penalty", 1.0)))
    assert all(math.isfinite(r) and low <= r <= 1 for r in rewards.values())


PLANNERS = list(deepig.planners.NAMES)


@given(
    name=st.one_of(st.sampled_from(PLANNERS), junk),
    options=st.dictionaries(
        st.sampled_from(
            ["seed", "depth", "discount", "num_threads", "fit_fields", "lengthscale", "colour"]
        ),
        anything,
        max_size=2,
    ),
    seeds=st.one_of(st.lists(anything, min_size=1, max_size=2), junk),
)
def test_planners(name, options, seeds):
    try:
        p = deepig.planners.make(name, **options)
        out = p.evaluate(seeds, **SMALL)
    except CLEAN as e:
        _clean(e)
        return
    assert np.isfinite(out["auc"]).all()


@given(
    options=st.dictionaries(
        st.sampled_from(
            [
                "threads",
                "units",
                "minutes",
                "agent_steps",
                "eval_interval",
                "eval_episodes",
                "checkpoint_minutes",
                "seed",
                "lr",
                "gamma",
                "entropy_coef",
                "tmax",
                "epochs",
                "reward_scale",
                "preset",
                "robots",
                "task",
            ]
        ),
        anything,
        max_size=3,
    )
)
def test_trainer_constructor(options):
    options.setdefault("agent_steps", 200)
    try:
        trainer = deepig.Trainer(progress=False, **{**SMALL, **options})
    except CLEAN as e:
        _clean(e)
        return
    assert trainer.agent_steps >= 0


@given(
    seed=anything,
    field=st.one_of(
        hnp.arrays(np.float64, st.sampled_from([(5, 5), (4, 5), (5,)]), elements=floats), junk
    ),
    starts=st.one_of(
        hnp.arrays(np.int64, st.sampled_from([(2, 2), (1, 2), (2,)]), elements=st.integers(-2, 7)),
        junk,
    ),
    out=st.one_of(
        st.none(),
        hnp.arrays(
            st.sampled_from([np.float32, np.float64]),
            st.sampled_from([(2, 1, 10, 10), (2, 10, 10)]),
        ),
        junk,
    ),
)
def test_world_methods(seed, field, starts, out):
    w = deepig.World(deepig.make_config(num_robots=2, **SMALL))
    try:
        w.reset(seed)
    except CLEAN as e:
        _clean(e)
        w.reset(0)
    try:
        w.reset_to(field, starts)
    except CLEAN as e:
        _clean(e)
    assert np.isfinite(w.field).all()
    try:
        obs = w.observations(out) if out is not None else w.observations()
    except CLEAN as e:
        _clean(e)
        return
    assert np.isfinite(obs).all() and obs.min() >= 0 and obs.max() <= 1


@given(a=cells, b=cells, z=anything)
def test_gp_methods(a, b, z):
    g = gp.GP(4, 4, 1.5, 1.0, 0.1)
    g.add(5, 0.3)
    for call in (
        lambda: g.covariance(a, b),
        lambda: g.covariance_row(a),
        lambda: g.mean_if_added(a, z),
    ):
        try:
            r = call()
        except CLEAN as e:
            _clean(e)
            continue
        assert np.isfinite(r).all()
    assert g.num_measurements == 1
    assert math.isfinite(g.mutual_information()) and np.isfinite(g.cholesky()).all()


@given(
    data=st.one_of(
        st.binary(max_size=64), st.just(b'{"format": "deepig-evaluation-1"}'), st.just(b"[]")
    )
)
def test_evaluation_load_of_junk_files(data):
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "ev.json"
        path.write_bytes(data)
        try:
            deepig.Evaluation.load(path)
        except CLEAN as e:
            _clean(e)


# --- RL-library adapters ----------------------------------------------------------------


@given(
    num_envs=st.one_of(st.integers(1, 3), anything),
    num_threads=st.one_of(st.none(), anything),
    observation=st.one_of(st.sampled_from(["uint8", "float32"]), junk),
    seed=st.one_of(st.none(), anything),
    acts=actions(),
    indices=st.one_of(st.none(), anything, st.lists(ints, max_size=3)),
)
def test_sb3_adapter(num_envs, num_threads, observation, seed, acts, indices):
    sb3 = pytest.importorskip("deepig.adapters.sb3")
    assume(not (type(num_envs) is int and 3 < num_envs <= 2**31 - 1))
    try:
        env = sb3.SB3VecEnv(
            num_envs=num_envs, num_threads=num_threads, observation=observation, **SMALL
        )
    except CLEAN as e:
        _clean(e)
        return
    try:
        env.seed(seed)
    except CLEAN as e:
        _clean(e)
    obs = env.reset()
    assert np.isfinite(obs).all()
    try:
        _, rewards, _, _ = env.step(acts)
    except CLEAN as e:
        _clean(e)
    else:
        assert np.isfinite(rewards).all() and (np.abs(rewards) <= 1).all()
    try:
        assert len(env.get_attr("config", indices)) >= 1
    except CLEAN as e:
        _clean(e)


@given(
    kw=config_kwargs(),
    render_mode=st.one_of(st.sampled_from([None, "rgb_array"]), junk),
    seed=st.one_of(st.none(), anything),
    action=st.one_of(st.integers(-1, 4), anything),
)
def test_gym_adapter(kw, render_mode, seed, action):
    gym = pytest.importorskip("deepig.adapters.gym")
    kw.pop("num_robots", None)
    try:
        env = gym.DeepIGEnv(render_mode=render_mode, **kw)
    except CLEAN as e:
        _clean(e)
        return
    try:
        env.reset(seed=seed)
    except CLEAN as e:
        _clean(e)
        env.reset(seed=0)
    try:
        _, reward, _, _, _ = env.step(action)
    except CLEAN as e:
        _clean(e)
        return
    assert math.isfinite(reward) and abs(reward) <= 1


# The first RLlib config an example builds imports and registers RLlib's modules, which
# took 6 s on a loaded 2-core machine (over the ci profile's 5 s): this group gets the
# figures' longer deadline, which still catches a hang.
_ADAPTER_DEADLINE = 20000


@settings(deadline=_ADAPTER_DEADLINE)
@given(
    env_config=st.one_of(st.none(), anything, st.just(dict(SMALL)), st.just({"nope": 1})),
    robots=st.one_of(st.integers(1, 3), anything),
    lr=anything,
    runners=anything,
    hiddens=st.one_of(st.just((16,)), anything, st.tuples(ints)),
    filters=st.one_of(st.none(), anything, st.lists(st.lists(ints, max_size=4), max_size=2)),
    seed=st.one_of(st.none(), anything),
    categorical=anything,
)
def test_rllib_and_torchrl_adapters(
    env_config, robots, lr, runners, hiddens, filters, seed, categorical
):
    rllib = pytest.importorskip("deepig.adapters.rllib")
    torchrl = pytest.importorskip("deepig.adapters.torchrl")
    try:
        rllib.make_env(env_config)
    except CLEAN as e:
        _clean(e)
    try:
        rllib.ppo_config(
            num_robots=robots,
            lr=lr,
            num_env_runners=runners,
            hiddens=hiddens,
            conv_filters=filters,
            **SMALL,
        )
    except CLEAN as e:
        _clean(e)
    try:
        env = torchrl.make_env(seed=seed, categorical_actions=categorical, **SMALL)
    except CLEAN as e:
        _clean(e)
    else:
        assert env is not None


# --- deepig.plots and deepig.video ------------------------------------------------------

_CURVE_HEADER = "wall_seconds,env_steps,updates,mean_auc,std_auc,collision_rate\n"
_CURVE_FILES = {
    "good": _CURVE_HEADER + "0,0,0,100,5,0\n60,1000,10,90,4,0\n",
    "empty": "",
    "junk": "garbage\n1,2\n",
    "text": _CURVE_HEADER + "a,b,c,d,e,f\n",
    "binary": "\x00\xff\xfe",
}
curve_names = st.one_of(st.sampled_from([*_CURVE_FILES, "missing", "dir"]), junk)


def _curve_path(d: Path, name):
    if not isinstance(name, str):
        return name
    if name == "dir":
        return d
    return d / f"{name}.csv"


def _write_curves(d: Path) -> None:
    for name, text in _CURVE_FILES.items():
        (d / f"{name}.csv").write_text(text, encoding="latin-1")


outs = st.one_of(st.sampled_from(["o.png", "o.svg", "o.txt", "dir"]), junk)

# matplotlib's first import (and its font cache) takes seconds: pay it here, not inside
# the first example's deadline. Figures get a longer deadline than the rest (a loaded
# 2-core machine draws one in about a second); it still catches a hang.
_PLOT_DEADLINE = 20000
try:
    from deepig import plots as _plots

    _plots._pyplot()
except ImportError:  # matplotlib is an optional extra: those groups then skip
    pass


def _out(d: Path, out):
    if out == "dir":
        return d
    return d / out if isinstance(out, str) else out


@settings(max_examples=_examples(25), deadline=_PLOT_DEADLINE)
@given(
    curves=st.one_of(st.dictionaries(st.text(max_size=3), curve_names, max_size=2), junk),
    runs=st.one_of(
        st.dictionaries(st.text(max_size=3), st.lists(curve_names, max_size=2), max_size=2), junk
    ),
    x=st.one_of(st.sampled_from(["wall_seconds", "env_steps", "mean_auc"]), junk),
    points=anything,
    references=st.one_of(
        st.none(), junk, st.dictionaries(st.text(max_size=2), anything, max_size=2)
    ),
    out=outs,
    title=st.one_of(st.text(max_size=4), junk),
)
def test_learning_curve_plots(curves, runs, x, points, references, out, title):
    plots = pytest.importorskip("deepig.plots")
    pytest.importorskip("matplotlib")

    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        _write_curves(d)
        if isinstance(curves, dict):
            curves = {k: _curve_path(d, v) for k, v in curves.items()}
        if isinstance(runs, dict):
            runs = {k: [_curve_path(d, p) for p in v] for k, v in runs.items()}
        target = _out(d, out)
        calls = [
            lambda: plots.plot_learning_curves(curves, target, references, title, x),
            lambda: plots.plot_seed_spread(runs, target, references, title, x, points),
            lambda: plots.plot_training_stats(curves, target, title),
            lambda: plots.plot_auc_vs_time(
                {"a": {"wall_seconds": [0, 1], "mean_auc": [2, points]}}, target, references
            ),
        ]
        for call in calls:
            try:
                written = call()
            except CLEAN as e:
                _clean(e)
                continue
            assert Path(written).is_file()


EVALUATION = deepig.evaluate(["random", "meander"], episodes=2, seed=0, entropy=True, **SMALL)


@settings(max_examples=_examples(25), deadline=_PLOT_DEADLINE)
@given(
    evaluation=st.one_of(st.just(EVALUATION), junk),
    methods=st.one_of(st.none(), junk, st.lists(st.sampled_from(["random", "meander", "x"]))),
    band=anything,
    out=outs,
    title=st.one_of(st.none(), st.text(max_size=4), junk),
)
def test_evaluation_plots(evaluation, methods, band, out, title):
    plots = pytest.importorskip("deepig.plots")
    pytest.importorskip("matplotlib")

    with tempfile.TemporaryDirectory() as tmp:
        target = _out(Path(tmp), out)
        for call in (
            lambda: plots.plot_nrmse(evaluation, target, methods, title, band),
            lambda: plots.plot_entropy(evaluation, target, methods, title),
            lambda: plots.plot_auc_bars(evaluation, target, title),
        ):
            try:
                written = call()
            except CLEAN as e:
                _clean(e)
                continue
            assert Path(written).is_file()


@settings(max_examples=_examples(20), deadline=_PLOT_DEADLINE)
@given(
    method=st.one_of(st.sampled_from(["random", "meander", "pretrained:nope"]), junk),
    seed=anything,
    robots=st.one_of(st.integers(1, 3), anything),
    task=st.one_of(st.sampled_from(["boxes", "gaussian", "nope"]), junk),
    animation=st.one_of(st.none(), st.sampled_from(["a.gif", "a.avi", "a.txt", "dir"]), junk),
)
def test_episode_plot(method, seed, robots, task, animation):
    plots = pytest.importorskip("deepig.plots")
    pytest.importorskip("matplotlib")

    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        anim = _out(d, animation) if animation is not None else None
        try:
            written = plots.plot_episode(
                method, d / "e.png", seed=seed, task=task, robots=robots, animation=anim, **SMALL
            )
        except CLEAN as e:
            _clean(e)
            return
        assert Path(written).is_file()


frames = st.one_of(
    junk,
    st.lists(
        st.one_of(
            hnp.arrays(
                st.sampled_from([np.uint8, np.float64, np.int16]),
                st.sampled_from([(8, 8, 3), (8, 8), (0, 0, 3), (9, 8, 3), (8, 8, 4)]),
            ),
            junk,
        ),
        max_size=3,
    ),
)


@given(
    frames=frames,
    fps=anything,
    path=st.one_of(st.sampled_from(["a.gif", "a.avi", "a.mp4", "a.png", "dir"]), junk),
)
def test_video(frames, fps, path):
    from deepig import _core, video

    with tempfile.TemporaryDirectory() as tmp:
        target = _out(Path(tmp), path)
        for call in (
            lambda: video.save_gif(frames, target, fps),
            lambda: video.save_video(frames, target, fps),
            lambda: _core.write_video(str(target), frames, fps),
        ):
            try:
                written = call()
            except CLEAN as e:
                _clean(e)
                continue
            if written is not None:
                assert Path(written).is_file()


# --- deepig.tune and deepig.distributed (argument checks: nothing reaches Ray) ---------


class _ReachedRay(Exception):
    """Raised in place of starting Ray: every argument passed the checks."""


@settings(max_examples=_examples(60))
@given(
    space=st.one_of(
        st.just({"lr": 1e-4}),
        junk,
        ints,
        st.dictionaries(
            st.sampled_from(["lr", "gamma", "nope", "seed", "rows", "view"]), anything, max_size=2
        ),
    ),
    which=st.sampled_from(
        [
            "agent_steps",
            "seeds",
            "threads",
            "units",
            "eval_interval",
            "eval_episodes",
            "scheduler",
            "grace_agent_steps",
            "reduction_factor",
            "compare_agent_steps",
            "num_samples",
            "address",
            "max_concurrent",
            "out",
            "name",
            "verbose",
            "task",
            "robots",
        ]
    ),
    value=anything,
)
def test_tune_arguments(space, which, value):
    from deepig import tune

    def no_ray():
        raise _ReachedRay

    real = tune._require_ray
    tune._require_ray = no_ray
    try:
        with tempfile.TemporaryDirectory() as tmp:
            kw = dict(agent_steps=100, out=Path(tmp) / "t", **SMALL)
            kw[which] = value
            try:
                tune.tune_trainer(space, **kw)
            except _ReachedRay:
                pass
            except CLEAN as e:
                _clean(e)
    finally:
        tune._require_ray = real


@given(items=st.one_of(junk, st.lists(st.one_of(st.text(max_size=8), ints), max_size=3)))
def test_tune_command_line_values(items):
    from deepig import tune

    for grid in (True, False):
        try:
            tune.parse_assignments(items, grid)
        except CLEAN as e:
            _clean(e)


@settings(max_examples=_examples(60))
@given(
    which=st.sampled_from(
        [
            "address",
            "workers",
            "task",
            "robots",
            "units",
            "minutes",
            "agent_steps",
            "out",
            "resume",
            "eval_interval",
            "eval_episodes",
            "checkpoint_minutes",
            "seed",
            "progress",
            "worker_cpus",
            "max_restarts",
            "max_replacements",
            "preset",
            "lr",
            "gamma",
        ]
    ),
    value=anything,
)
def test_distributed_trainer_constructor(which, value):
    from deepig import distributed

    kw: dict = dict(agent_steps=100, progress=False, **SMALL)
    kw[which] = value
    assume(not (which == "units" and type(value) is int and 64 < value <= 2**31))
    try:
        trainer = distributed.DistributedTrainer(**kw)
    except CLEAN as e:
        _clean(e)
        return
    assert trainer.num_workers >= 1 and trainer.agent_steps >= 1


# --- The rest of the public API: shipped agents, curves, helpers ------------------------

ENV = deepig.parallel_env(**SMALL)


@given(
    obs=st.one_of(junk, hnp.arrays(np.float32, st.sampled_from([(1, 1, 42, 42), (1, 42, 42)]))),
    cells=st.one_of(junk, st.lists(cells, max_size=3)),
    values=st.one_of(junk, st.lists(anything, max_size=3)),
    hyper=st.tuples(anything, anything, anything),
    name=st.one_of(junk, st.sampled_from(["boxes-n1", "nope"])),
    task=st.one_of(junk, st.sampled_from(["boxes", "gaussian", "nope"])),
    robots=st.one_of(st.integers(1, 5), anything),
    estimator=st.one_of(junk, st.sampled_from(["mean", "gp", "x"])),
    agent=st.one_of(junk, st.sampled_from(["robot_0", "robot_9"])),
    record=st.one_of(junk, st.dictionaries(st.sampled_from(["name", "kind", "auc"]), anything)),
    path=st.one_of(junk, st.sampled_from(["junk.csv", "missing.csv", "dir"])),
)
def test_remaining_public_functions(
    obs, cells, values, hyper, name, task, robots, estimator, agent, record, path
):
    g = gp.GP(4, 4, 1.5, 1.0, 0.1)
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        (d / "junk.csv").write_text("garbage\n1,2\n")
        target = d if path == "dir" else (d / path if isinstance(path, str) else path)
        calls = [
            lambda: POLICY.evaluate_outputs(obs, POLICY.initial_state(1)),
            lambda: g.add_many(cells, values),
            lambda: gp.grid_log_marginal_likelihood(
                np.random.default_rng(0).random((2, 4, 4)), *hyper
            ),
            lambda: deepig.pretrained(task, robots, estimator),
            lambda: deepig.shipped.load_named(name),
            lambda: ENV.observation_space(agent),
            lambda: ENV.action_space(agent),
            lambda: deepig.MethodResult.from_dict(record),
            lambda: deepig.read_learning_curve(target),
            lambda: datasets.fingerprint(values),
            lambda: deepig.config_dict(record),
            lambda: deepig.planners.run_episodes(name, deepig.VecEnv(num_envs=1, **SMALL)),
        ]
        for call in calls:
            try:
                call()
            except CLEAN as e:
                _clean(e)
    assert np.isfinite(g.mean).all()

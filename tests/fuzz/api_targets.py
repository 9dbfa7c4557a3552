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
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

settings.register_profile(
    "ci",
    max_examples=40,
    deadline=5000,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.register_profile(
    "deep",
    max_examples=1500,
    deadline=10000,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)
settings.load_profile(os.environ.get("DEEPIG_FUZZ_PROFILE", "ci"))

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
STR_FIELDS = {
    "generator": ["boxes", "gaussian", "gp", "dataset", "plasma"],
    "estimator": ["mean", "gp", "oracle"],
    "reward_mode": ["individual", "team", "selfish"],
    "render": ["measurements", "estimate", "ascii"],
    "view": ["global", "egocentric", "third"],
    "dataset_order": ["random", "sequential", "shuffled"],
}
# A small valid base so that accepted configs are cheap to run.
SMALL = dict(rows=5, cols=5, nt=12, obs_height=10, obs_width=10)


@st.composite
def config_kwargs(draw):
    """SMALL plus up to three fields set to generated (often invalid) values."""
    kw = dict(SMALL)
    for _ in range(draw(st.integers(0, 3))):
        field = draw(st.sampled_from(INT_FIELDS + FLOAT_FIELDS + list(STR_FIELDS)))
        if field in STR_FIELDS:
            kw[field] = draw(st.one_of(st.sampled_from(STR_FIELDS[field]), junk))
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
        assert np.isfinite(r).all() and (np.abs(r) <= 1).all()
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
    assert all(math.isfinite(r) and -1 <= r <= 1 for r in rewards.values())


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

"""deepig.evaluate: same seeds for every method, metrics checked against plain loops."""

from __future__ import annotations

import json
import math

import deepig
import numpy as np
import pytest
from deepig import planners
from deepig.evaluate import Evaluation
from deepig.plots import plot_auc_bars, plot_entropy, plot_episode, plot_nrmse

SEED = 12_345


@pytest.fixture(scope="module")
def policy() -> deepig.Policy:
    return deepig.Policy(deepig.nn_init(3), metadata={"name": "untrained"})


def _python_loop(agent, episodes: int, robots: int = 1, **config):
    """The shared Python evaluation loop on a VecEnv (env i gets seed SEED + i)."""
    env = deepig.VecEnv(num_envs=episodes, num_robots=robots, **config)
    return planners.run_episodes(agent, env, seed=SEED)


def _cover_steps(history: np.ndarray, cells: int) -> int:
    """First t at which every cell was visited, from a (t+1, N, 2) position history."""
    seen: set[tuple[int, int]] = set()
    for t, step in enumerate(history):
        seen.update((int(r), int(c)) for r, c in step)
        if len(seen) == cells:
            return t
    return -1


def test_every_method_sees_the_same_episodes(policy: deepig.Policy) -> None:
    ev = deepig.evaluate(["meander", "random", policy], episodes=12, seed=SEED, robots=2)
    # Deterministic methods reproduce the Python loop step by step (a random planner's
    # own stream is seeded from the episode's seed in evaluate, from the env index in
    # the loop, so only its fields and starts agree).
    ref = _python_loop(planners.make("meander", seed=0), 12, robots=2)
    np.testing.assert_allclose(ev["meander"].nrmse, ref["nrmse"], rtol=0, atol=1e-12)
    np.testing.assert_array_equal(ev["meander"].collisions, ref["collisions"])
    np.testing.assert_array_equal(ev["random"].nrmse[:, 0], ref["nrmse"][:, 0])
    ref = _python_loop(policy, 12, robots=2)
    np.testing.assert_allclose(ev["untrained"].nrmse, ref["nrmse"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ev["untrained"].auc, ref["auc"], rtol=1e-12)
    # Same fields: the NRMSE at t = 0 (start cells measured) is identical everywhere.
    np.testing.assert_array_equal(ev["meander"].nrmse[:, 0], ev["untrained"].nrmse[:, 0])


def test_statistics_match_numpy() -> None:
    ev = deepig.evaluate(["smart_random"], episodes=40, seed=SEED)
    m = ev["smart_random"]
    auc = m.nrmse[:, 1:].sum(axis=1)
    np.testing.assert_allclose(m.auc, auc, rtol=1e-12)
    assert m.auc_mean == pytest.approx(auc.mean())
    sd = auc.std(ddof=1)
    assert m.auc_std == pytest.approx(sd)
    half = 1.959963984540054 * sd / math.sqrt(40)
    assert m.auc_ci95 == pytest.approx((auc.mean() - half, auc.mean() + half))
    np.testing.assert_allclose(m.nrmse_mean, m.nrmse.mean(axis=0))
    s = m.summary()
    assert s["episodes"] == 40 and s["auc_ci95_low"] < s["auc_mean"] < s["auc_ci95_high"]


def test_cover_steps_and_collisions_from_position_histories(policy: deepig.Policy) -> None:
    ev = deepig.evaluate([policy, "smart_random"], episodes=6, seed=SEED, robots=3, eta=1.0)
    assert (ev["smart_random"].collisions == 0).all()  # collision-free by construction
    m = ev["untrained"]
    assert m.collisions.sum() > 0  # an untrained net with eta = 1 does collide
    for i in range(6):
        world = deepig.World(deepig.make_config(num_robots=3, eta=1.0))
        world.reset(SEED + i)
        state = policy.initial_state(3)
        while not world.truncated:
            actions, state = policy.act(world.observations(), state)
            world.step(actions)
        assert m.cover_step[i] == _cover_steps(world.position_history, 100)
        assert m.collisions[i] == world.collisions
        assert m.coverage[i] == pytest.approx(world.coverage)
    s = deepig.evaluate(["smart_random"], episodes=30, seed=SEED, robots=3)["smart_random"]
    assert (s.cover_step >= 0).any() and (s.cover_step <= 140).all()
    assert s.covered_share == pytest.approx(np.mean(s.cover_step >= 0))


def test_meander_cover_steps_by_hand() -> None:
    # One robot: walk to the nearest corner, then rows*cols - 1 = 99 steps of sweep.
    ev = deepig.evaluate(["meander"], episodes=5, seed=SEED)
    for i in range(5):
        world = deepig.World(deepig.make_config())
        world.reset(SEED + i)
        r, c = (int(v) for v in world.position_history[0, 0])
        to_corner = min(r, 9 - r) + min(c, 9 - c)
        assert ev["meander"].cover_step[i] == to_corner + 99


def test_entropy_curve_equals_a_gp_conditioned_on_the_path(policy: deepig.Policy) -> None:
    ev = deepig.evaluate(["gp_mi", policy], episodes=3, seed=SEED, rows=6, cols=6)
    assert ev.entropy_gp is not None  # a GP planner is involved: recorded by default
    hyper = deepig.gp.Hyperparameters(*ev.entropy_gp)
    world = deepig.World(deepig.make_config(rows=6, cols=6))
    world.reset(SEED + 1)
    state = policy.initial_state(1)
    gp = deepig.gp.GP(6, 6, *hyper)
    while not world.truncated:
        actions, state = policy.act(world.observations(), state)
        world.step(actions)
    hist = world.position_history[:, 0]
    field = np.asarray(world.field)
    for t, (r, c) in enumerate(hist):
        gp.add((int(r), int(c)), float(field[r, c]))
        assert ev["untrained"].entropy[1, t] == pytest.approx(gp.entropy(), rel=1e-9)
    assert ev["gp_mi"].entropy.shape == (3, 141)
    no = deepig.evaluate(["meander"], episodes=2, seed=SEED)
    assert no["meander"].entropy is None and no.entropy_gp is None


def test_results_do_not_depend_on_the_thread_count(policy: deepig.Policy) -> None:
    kw = dict(episodes=34, seed=SEED, robots=2, nt=25)  # two batches of <= 32 episodes
    for greedy in (True, False):
        a = deepig.evaluate([policy], num_threads=1, greedy=greedy, **kw)["untrained"]
        b = deepig.evaluate([policy], num_threads=2, greedy=greedy, **kw)["untrained"]
        np.testing.assert_array_equal(a.nrmse, b.nrmse)
    sampled = deepig.evaluate([policy], greedy=False, **kw)["untrained"]
    greedy = deepig.evaluate([policy], greedy=True, **kw)["untrained"]
    assert not np.array_equal(sampled.auc, greedy.auc)


def test_model_based_scores_every_method_with_the_gp_estimate(policy: deepig.Policy) -> None:
    ev = deepig.evaluate(["meander", policy], episodes=3, seed=SEED, estimator="gp",
                         est_lengthscale=2.0, est_sigma_f=1.5, est_sigma_n=0.1)
    assert ev.config["estimator"] == "gp" and ev.entropy_gp == (2.0, 1.5, 0.1)
    env = deepig.VecEnv(num_envs=3, estimator="gp", est_lengthscale=2.0, est_sigma_f=1.5,
                        est_sigma_n=0.1)
    ref = planners.run_episodes(planners.make("meander", seed=0), env, seed=SEED)
    np.testing.assert_allclose(ev["meander"].nrmse, ref["nrmse"], atol=1e-12)
    plain = deepig.evaluate(["meander"], episodes=3, seed=SEED)["meander"]
    assert not np.allclose(plain.nrmse, ev["meander"].nrmse)  # a different estimate


def test_save_load_round_trip(tmp_path, policy: deepig.Policy) -> None:
    ev = deepig.evaluate({"walk": "random", "net": policy}, episodes=4, seed=SEED, entropy=True)
    path = ev.save(tmp_path / "ev.json")
    back = Evaluation.load(path)
    assert back.names == ["walk", "net"] and back.table() == ev.table()
    for name in back.names:
        for key in ("nrmse", "auc", "collisions", "cover_step", "entropy"):
            np.testing.assert_array_equal(getattr(back[name], key), getattr(ev[name], key))
    summary = (tmp_path / "ev_summary.csv").read_text().splitlines()
    assert summary[0].startswith("method,kind,episodes,auc_mean") and len(summary) == 3
    curves = (tmp_path / "ev_curves.csv").read_text().splitlines()
    assert len(curves) == 1 + 2 * 141
    (tmp_path / "bad.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(ValueError, match="not a deepig evaluation"):
        Evaluation.load(tmp_path / "bad.json")
    (tmp_path / "junk.json").write_text("{")
    with pytest.raises(ValueError, match="not an evaluation file"):
        Evaluation.load(tmp_path / "junk.json")


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(methods=["walk"]), "methods: unknown method 'walk'"),
        (dict(methods=[]), "at least one method"),
        (dict(methods=[3.5]), "methods: cannot evaluate a float"),
        (dict(methods=["random", "random"]), "labels must be unique"),
        (dict(methods=["random"], episodes=0), r"episodes must be in \[1, 10000000\]"),
        (dict(methods=["random"], episodes=2**64), r"episodes must be in \[1, 10000000\]"),
        (dict(methods=["random"], episodes=10**7), "more than the 4 GB limit"),
        (dict(methods=["random"], robots=0), r"robots must be in \[1, "),
        (dict(methods=["random"], seed=-1), r"seed must be in \[0, 18446744073709551615\]"),
        (dict(methods=["random"], seed=2**64 - 1, episodes=2), "seed \\+ episodes - 1"),
        (dict(methods=["random"], num_threads=0), r"num_threads must be in \[1, 1024\]"),
        (dict(methods=["random"], num_threads=2**31), r"num_threads must be in \[1, 1024\]"),
        (dict(methods=None), "methods: expected a list"),
        (dict(methods=["random"], greedy="yes"), "greedy must be a bool"),
        (dict(methods=["random"], task="moon"), "unknown task 'moon'"),
        (dict(methods=["pretrained:nope"]), "no shipped agent 'nope'"),
    ],
)
def test_bad_input_names_the_parameter(kwargs, match) -> None:
    with pytest.raises((ValueError, TypeError), match=match):
        deepig.evaluate(**kwargs)


def test_estimate_render_policy_needs_the_gp_estimator(policy: deepig.Policy) -> None:
    p = deepig.Policy(policy.params, metadata={"env": {"render": "estimate"}})
    with pytest.raises(ValueError, match="estimator='gp'"):
        deepig.evaluate([p], episodes=2)


def test_plots_write_pngs(tmp_path, policy: deepig.Policy) -> None:
    ev = deepig.evaluate(["meander", policy], episodes=4, seed=SEED, entropy=True, nt=40)
    for fn, name in ((plot_nrmse, "n.png"), (plot_entropy, "e.png"), (plot_auc_bars, "b.png")):
        out = fn(ev, tmp_path / name)
        assert out.stat().st_size > 5000
    with pytest.raises(ValueError, match="entropy"):
        plot_entropy(deepig.evaluate(["meander"], episodes=2), tmp_path / "x.png")
    pic = plot_episode(policy, tmp_path / "ep.png", seed=2, robots=2, nt=30,
                       animation=tmp_path / "a.gif")
    assert pic.stat().st_size > 5000 and (tmp_path / "a.gif").stat().st_size > 5000


def test_cli_evaluate_writes_table_and_figures(tmp_path, capsys) -> None:
    from deepig.cli import main

    rc = main(["evaluate", "--methods", "random", "meander", "--episodes", "5",
               "--out", str(tmp_path), "--entropy"])
    assert rc == 0
    out = capsys.readouterr().out
    assert "| meander |" in out and "/ meander" in out
    for name in ("evaluation.json", "evaluation_summary.csv", "nrmse.png", "auc.png",
                 "entropy.png", "table.md"):
        assert (tmp_path / name).is_file(), name
    assert Evaluation.load(tmp_path / "evaluation.json").episodes == 5


def test_terrain_task_windows_of_the_shipped_raster() -> None:
    raster = deepig.datasets.terrain()
    assert raster.shape == (344, 403)
    world = deepig.World(deepig.make_config(**deepig.datasets.task_fields("terrain")))
    world.reset(7)
    field = np.asarray(world.field)
    assert field.min() == pytest.approx(0.0) and field.max() == pytest.approx(4.0)
    # The field is some 80 x 80 window, 8 x 8 block means, min-max scaled to [0, 4].
    b = deepig.datasets.TERRAIN_BLOCK
    csum = np.pad(raster, ((1, 0), (1, 0))).cumsum(0).cumsum(1)
    found = False
    for r0 in range(raster.shape[0] - 10 * b + 1):
        rows = r0 + b * np.arange(11)
        for c0 in range(raster.shape[1] - 10 * b + 1):
            cols = c0 + b * np.arange(11)
            s = csum[np.ix_(rows, cols)]
            blocks = (s[1:, 1:] - s[:-1, 1:] - s[1:, :-1] + s[:-1, :-1]) / (b * b)
            lo, hi = blocks.min(), blocks.max()
            if hi > lo and np.allclose(4.0 * (blocks - lo) / (hi - lo), field, atol=1e-9):
                found = True
                break
        if found:
            break
    assert found

"""The egocentric view option: validation, and policies carry their view."""

import deepig
import numpy as np
import pytest


def test_unknown_view_is_rejected_by_name():
    with pytest.raises(ValueError, match="view"):
        deepig.make_config(view="allocentric")


def test_egocentric_view_needs_room_for_the_whole_canvas():
    with pytest.raises(ValueError, match="obs_height"):
        deepig.make_config(view="egocentric", rows=10, cols=10, obs_height=18, obs_width=42)
    with pytest.raises(ValueError, match="obs_width"):
        deepig.make_config(view="egocentric", rows=10, cols=10, obs_height=42, obs_width=18)
    deepig.make_config(view="egocentric", rows=10, cols=10, obs_height=19, obs_width=19)


def test_egocentric_centre_is_always_the_observer():
    env = deepig.parallel_env(num_robots=3, view="egocentric", rows=10, cols=10)
    obs, _ = env.reset(seed=3)
    rng = np.random.default_rng(0)
    while env.agents:
        for o in obs.values():
            # Centre cell of the 19 x 19 canvas: pixel rows/cols [floor(9*42/19), ...) =
            # [19, 21); its top row holds the observer's horizontal bar.
            assert np.all(o[0, 19, 19:21] == 0.0)
        obs, *_ = env.step({a: int(rng.integers(4)) for a in env.agents})


def test_policy_evaluates_in_the_view_it_was_trained_in(tmp_path):
    tr = deepig.Trainer(
        task="boxes",
        robots=1,
        threads=1,
        units=1,
        agent_steps=200,
        eval_episodes=0,
        progress=False,
        out=tmp_path,
        view="egocentric",
        preset="paper",
    )
    policy = tr.train()
    assert policy.metadata["env"]["view"] == "egocentric"
    assert policy.metadata["preset"] == "paper"
    own = policy.evaluate(episodes=4)["mean_auc"]
    assert own == policy.evaluate(episodes=4, view="egocentric")["mean_auc"]
    loaded = deepig.Policy.load(tmp_path / "checkpoint.ckpt")
    assert loaded.evaluate(episodes=4)["mean_auc"] == own


def test_presets():
    assert deepig.PRESETS["paper"]["view"] == "global"
    assert {k: deepig.PRESETS["paper"][k] for k in deepig.TABLE_I} == deepig.TABLE_I
    with pytest.raises(ValueError, match="preset"):
        deepig.Trainer(agent_steps=10, preset="best", progress=False)


def test_coverage_bonus_adds_to_new_cells_only():
    """Rewards with a bonus = rewards without it + bonus where the cell was unmeasured."""
    base = deepig.World(deepig.make_config(num_robots=3, eta=1.0))
    bonus = deepig.World(deepig.make_config(num_robots=3, eta=1.0, coverage_bonus=0.25))
    rng = np.random.default_rng(5)
    base.reset(seed=9)
    bonus.reset(seed=9)
    seen_new = seen_old = 0
    while not base.truncated:
        counts = np.asarray(base.counts).reshape(base.config.rows, base.config.cols).copy()
        actions = rng.integers(0, 4, 3)
        base.step(actions)
        bonus.step(actions)
        for m, (r, c) in enumerate(base.positions):
            want = base.rewards[m]
            if not base.collided[m] and counts[r, c] == 0:
                want = min(1.0, want + 0.25)  # a reward never exceeds 1
                seen_new += 1
            elif not base.collided[m]:
                seen_old += 1
            assert bonus.rewards[m] == pytest.approx(want, abs=1e-6)
    assert seen_new > 0 and seen_old > 0


def test_coverage_bonus_never_lifts_a_reward_above_one():
    """The largest bonus on the first, most informative steps: rewards stay in [-1, 1]."""
    w = deepig.World(
        deepig.make_config(rows=3, cols=3, obs_height=5, obs_width=5, coverage_bonus=1.0, nt=20)
    )
    rng = np.random.default_rng(1)
    for seed in range(5):
        w.reset(seed=seed)
        while not w.truncated:
            w.step(rng.integers(0, 4, 1))
            assert -1.0 <= w.rewards[0] <= 1.0


@pytest.mark.parametrize("value", [-0.1, 100.5, float("nan"), float("inf")])
def test_collision_penalty_range(value):
    """A bad collision_penalty names the field and its range (docs/semantics.md)."""
    with pytest.raises(ValueError, match=r"'collision_penalty'.*\[0, 100\]"):
        deepig.make_config(collision_penalty=value)


def test_coverage_bonus_range():
    with pytest.raises(ValueError, match="coverage_bonus"):
        deepig.make_config(coverage_bonus=-0.1)
    with pytest.raises(ValueError, match="coverage_bonus"):
        deepig.make_config(coverage_bonus=float("inf"))

"""deepig.planners: hand-built cases with a known right move, collision-freedom, and the
shared agent interface."""

import deepig
import numpy as np
import pytest
from deepig import planners

GP = {"lengthscale": 2.0, "sigma_f": 1.0, "sigma_n": 0.1}
UP, LEFT, DOWN, RIGHT = 0, 1, 2, 3


def _make(name, **kw):
    if name.startswith("gp_"):
        kw = {**GP, **kw}
    return planners.make(name, **kw)


def _world(rows, cols, field=None, starts=((0, 0),)):
    config = deepig.make_config(
        rows=rows, cols=cols, num_robots=len(starts), obs_height=2 * rows, obs_width=2 * cols
    )
    world = deepig.World(config)
    world.reset_to(np.zeros((rows, cols)) if field is None else field, np.array(starts))
    return world


def _act(planner, world):
    actions, _ = planner.act(None, planner.initial_state(world))
    return actions


@pytest.mark.parametrize("rows, cols", [(10, 10), (4, 7), (6, 3)])
def test_meander_covers_empty_grid_from_a_corner(rows, cols):
    for start in [(0, 0), (0, cols - 1), (rows - 1, 0), (rows - 1, cols - 1)]:
        world = _world(rows, cols, starts=(start,))
        planner = planners.make("meander")
        state = planner.initial_state(world)
        for _ in range(rows * cols - 1):
            assert world.coverage < 1.0
            actions, state = planner.act(None, state)
            world.step(actions)
        assert world.coverage == 1.0
        assert world.t == rows * cols - 1


def test_meander_strips_for_two_robots():
    world = _world(10, 10, starts=((5, 0), (0, 9)))
    planner = planners.make("meander")
    state = planner.initial_state(world)
    for _ in range(49):
        actions, state = planner.act(None, state)
        world.step(actions)
    assert world.coverage == 1.0
    assert world.collisions == 0
    # Robot 1 started at the top: it swept rows 0..4; robot 0 rows 5..9.
    hist = world.position_history
    assert hist[:, 1, 0].max() <= 4 and hist[:, 0, 0].min() >= 5


def test_entropy_planner_leaves_a_cluster_of_measured_cells():
    world = _world(7, 7, starts=((2, 0),))
    for a in [RIGHT, RIGHT, RIGHT, DOWN, LEFT, LEFT, LEFT, DOWN, RIGHT, RIGHT, RIGHT, UP]:
        world.step([a])
    assert tuple(world.positions[0]) == (3, 3)  # on the edge of the measured 3x4 block
    for seed in range(5):
        assert _act(_make("gp_entropy", seed=seed), world)[0] == RIGHT


def test_mi_prefers_a_central_cell_over_a_corner():
    # From (0, 1): corner (0, 0), edge (0, 2) and interior (1, 1) are equally far from
    # the one measurement; the interior cell is the best predicted by the rest.
    for seed in range(5):
        world = _world(5, 5, starts=((0, 1),))
        assert _act(_make("gp_mi", seed=seed), world)[0] == DOWN
    seen = {
        int(_act(_make("gp_entropy", seed=s), _world(5, 5, starts=((0, 1),)))[0]) for s in range(40)
    }
    assert seen == {LEFT, DOWN, RIGHT}  # the entropy planner sees a tie


def test_oracle_heads_for_the_tallest_box():
    field = np.zeros((9, 9))
    field[3:6, 0:2] = 4.0  # tall box, 3 moves left of (4, 4)
    field[3:6, 7:9] = 1.0  # short box, 3 moves right
    world = _world(9, 9, field, starts=((4, 4),))
    planner = planners.make("oracle")
    state = planner.initial_state(world)
    for _ in range(3):
        actions, state = planner.act(None, state)
        assert actions[0] == LEFT
        world.step(actions)
    assert tuple(world.positions[0]) == (4, 1)
    mirrored = _world(9, 9, field[:, ::-1].copy(), starts=((4, 4),))
    assert _act(planners.make("oracle"), mirrored)[0] == RIGHT


def test_smart_random_avoids_measured_cells():
    world = _world(5, 5, starts=((2, 1),))
    world.step([RIGHT])
    smart = {int(_act(planners.make("smart_random", seed=s), world)[0]) for s in range(60)}
    plain = {int(_act(planners.make("random", seed=s), world)[0]) for s in range(60)}
    assert smart == {UP, DOWN, RIGHT}
    assert plain == {UP, LEFT, DOWN, RIGHT}


@pytest.mark.parametrize("name", planners.NAMES)
@pytest.mark.parametrize("robots", [2, 3, 4])
def test_multi_robot_planners_never_collide(name, robots):
    result = _make(name).evaluate(
        range(40), num_threads=2, rows=5, cols=6, num_robots=robots, nt=80
    )
    assert result["collisions"].sum() == 0
    assert result["nrmse"].shape == (40, 81)
    np.testing.assert_allclose(result["auc"], result["nrmse"][:, 1:].sum(axis=1))


@pytest.mark.parametrize("name", planners.NAMES)
def test_planners_never_collide_through_a_vec_env(name):
    env = deepig.VecEnv(num_envs=6, num_threads=2, rows=6, cols=6, num_robots=4, nt=30)
    planner = _make(name, num_threads=2)
    out = planners.run_episodes(planner, env, seed=11)
    assert out["collisions"].sum() == 0
    # Planners follow the autoreset into the next episode too.
    out2 = planners.run_episodes(planner, env, seed=500)
    assert out2["collisions"].sum() == 0


def test_same_loop_and_c_evaluate_agree():
    # The C++ batch evaluation and the Python agent loop run the same episodes (meander
    # has no randomness, so the numbers must be identical).
    planner = planners.make("meander")
    env = deepig.VecEnv(num_envs=8, num_threads=2, num_robots=2)
    loop = planners.run_episodes(planner, env, seed=100)
    fast = planner.evaluate(range(100, 108), num_robots=2)
    np.testing.assert_array_equal(loop["auc"], fast["auc"])
    np.testing.assert_array_equal(loop["nrmse"], fast["nrmse"])


class _PolicyLike:
    """A stand-in with a learned Policy's interface (batched over leading dims)."""

    def initial_state(self, *batch):
        return np.zeros((*batch, 4), np.float32)

    def act(self, observations, state, greedy=True):
        # Always "down": the loop only needs the interface.
        assert observations.shape[:2] == state.shape[:2]
        return np.full(observations.shape[:2], DOWN, np.int64), state + 1


def test_one_loop_drives_planners_and_policies():
    env = deepig.VecEnv(num_envs=3, num_robots=2, nt=12)
    policy_out = planners.run_episodes(_PolicyLike(), env, seed=5)
    planner_out = planners.run_episodes(planners.make("meander"), env, seed=5)
    for out in (policy_out, planner_out):
        assert out["nrmse"].shape == (3, 13)
        assert out["auc"].shape == (3,)
    assert planner_out["collisions"].sum() == 0


def test_parallel_env_and_world_drivers():
    env = deepig.parallel_env(num_robots=3, nt=20)
    obs, _ = env.reset(seed=3)
    planner = planners.make("smart_random", seed=1)
    state = planner.initial_state(env)
    while env.agents:
        actions, state = planner.act(obs, state)
        assert set(actions) == set(env.agents)
        obs, _, _, _, infos = env.step(actions)
    assert env.world.collisions == 0
    world = deepig.World(deepig.make_config(num_robots=2))
    world.reset(5)
    actions, _ = planner.act(None, planner.initial_state(world))
    assert actions.shape == (2,) and actions.dtype == np.int32


def test_evaluate_entropy_curve_decreases():
    out = _make("gp_mi").evaluate(range(5), entropy=True, nt=30)
    ent = out["entropy"]
    assert ent.shape == (5, 31)
    assert np.all(np.diff(ent, axis=1) <= 1e-9)
    model = deepig.gp.GP(10, 10, **GP)
    assert ent[0, 0] < model.entropy()  # one measurement already taken at t = 0


def test_gp_planner_fits_hyperparameters_when_not_given():
    planner = planners.make("gp_entropy", fit_fields=4, fit_seed=77)
    config = deepig.make_config(generator="gaussian")
    hyper = planner.hyperparameters(config)
    expected = deepig.gp.fit(deepig.gp.sample_config_fields(config, 4, 77))
    assert hyper == pytest.approx(expected)
    out = planner.evaluate(range(3), generator="gaussian", nt=10)
    assert out["collisions"].sum() == 0
    core = planner.core(config)
    assert core.options["lengthscale"] == pytest.approx(hyper.lengthscale)


def test_bad_planner_options():
    with pytest.raises(ValueError, match="unknown planner"):
        planners.make("greedy")
    with pytest.raises(ValueError, match="takes no option"):
        planners.make("random", lengthscale=1.0)
    with pytest.raises(ValueError, match="takes no option"):
        planners.make("meander", depth=3)
    with pytest.raises(ValueError, match="all of lengthscale"):
        planners.make("gp_mi", lengthscale=1.0)
    with pytest.raises(ValueError, match="depth"):
        planners.make("oracle", depth=0).evaluate([1])
    with pytest.raises(ValueError, match="sigma_n"):
        planners.make("gp_mi", lengthscale=1.0, sigma_f=1.0, sigma_n=0.0).evaluate([1])
    with pytest.raises(TypeError, match="drives"):
        planners.make("random").initial_state(object())
    planner = planners.make("random")
    state = planner.initial_state(deepig.World(deepig.make_config()))
    with pytest.raises(ValueError, match="reset"):
        planner.act(None, state)
    core = planner.core(deepig.make_config())
    with pytest.raises(ValueError, match="built for"):
        world = deepig.World(deepig.make_config(rows=6))
        world.reset(1)
        core.act(world)


def test_posterior_sees_only_measurements_and_beats_the_meander():
    # Two worlds with the same measurements and different unmeasured cells: the
    # posterior planner (which reads only counts and measured values) makes the same
    # move from the same seed, where the oracle (which reads the field) does not.
    a = np.zeros((6, 6))
    b = np.zeros((6, 6))
    b[0, 3:6] = 3.0  # a box to the right, out of sight
    a[3:6, 0] = 3.0  # a box below, out of sight
    moves = {}
    for name in ("posterior", "oracle"):
        moves[name] = [int(_act(planners.make(name, seed=4), _world(6, 6, f))[0]) for f in (a, b)]
    assert moves["posterior"][0] == moves["posterior"][1]
    assert moves["oracle"] == [DOWN, RIGHT]
    # Over the same 60 boxes episodes it has a lower mean AUC than the meander.
    seeds = range(2_000, 2_060)
    post = planners.make("posterior", samples=32, seed=1).evaluate(seeds)["auc"].mean()
    meander = planners.make("meander").evaluate(seeds)["auc"].mean()
    assert post < 0.9 * meander


def test_posterior_options_and_tasks():
    assert "posterior" in planners.NAMES and "posterior" in planners.BOXES_ONLY
    p = planners.make("posterior", samples=8, tail_discount=0.0, depth=2, discount=0.8)
    assert p.evaluate([1, 2])["auc"].shape == (2,)
    with pytest.raises(ValueError, match="samples"):
        planners.make("posterior", samples=0)
    with pytest.raises(ValueError, match="tail_discount"):
        planners.make("posterior", tail_discount=1.5)
    # The lookahead's discount is in (0, 1]: 0 is refused when the planner is made, as
    # the C++ planner refuses it, rather than at its first decision.
    for name in ("oracle", "posterior"):
        with pytest.raises(ValueError, match=r"discount.*\(0, 1\]"):
            planners.make(name, discount=0.0)
        planners.make(name, discount=1.0)
    with pytest.raises(ValueError, match="takes no option"):
        planners.make("oracle", samples=4)
    with pytest.raises(ValueError, match=r"samples x 4\^depth"):
        planners.make("posterior", samples=4096, depth=8).evaluate([1])
    with pytest.raises(ValueError, match="boxes"):
        planners.make("posterior").evaluate([1], generator="gaussian")
    with pytest.raises(ValueError, match="noise_std"):
        planners.make("posterior").evaluate([1], noise_std=0.1)

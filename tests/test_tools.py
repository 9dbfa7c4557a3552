"""Tests of the research tools in tools/ that compute results (not only print them)."""

from __future__ import annotations

import sys
from pathlib import Path
from types import SimpleNamespace

import deepig
import numpy as np
import pytest
from deepig import _core

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
import greedy_returns  # noqa: E402
import informed_planners  # noqa: E402
import posterior_planner  # noqa: E402
import teacher_agreement  # noqa: E402
from average_weights import average  # noqa: E402


def _policy(value: float, steps: int, h: int = 6, w: int = 6) -> deepig.Policy:
    size = sum(int(np.prod(shape)) for _, shape in _core.nn_param_specs(h, w))
    params = np.full(size, value, np.float32)
    params[0] = steps  # tells the checkpoints apart beyond their mean
    return deepig.Policy(params, h, w, {"env_steps": steps, "name": f"at {steps}"})


def test_average_is_the_mean_of_the_checkpoints_in_training_order(tmp_path):
    """The averaged policy's parameters are the element-wise mean (hand-computed); its
    metadata is the last checkpoint's by agent-steps, whatever the file names, with the
    counters of the checkpoints it averaged."""
    paths = []
    for name, value, steps in (("b", 1.0, 300), ("a", 4.0, 100), ("c", -2.0, 200)):
        paths.append(_policy(value, steps).save(tmp_path / f"{name}.ckpt"))
    avg = average(paths)
    expected = np.full(avg.params.size, (1.0 + 4.0 - 2.0) / 3, np.float32)
    expected[0] = (300 + 100 + 200) / 3
    np.testing.assert_allclose(avg.params, expected, rtol=1e-6)
    assert avg.metadata["name"] == "at 300"
    assert avg.metadata["averaged_from"] == {"checkpoints": 3, "env_steps": [100, 200, 300]}


def test_average_keeps_the_lstm_size(tmp_path):
    """Networks of 40 LSTM units average into one of 40 units (and not into the default
    256); a 40-unit and a 41-unit network cannot be averaged."""
    size = sum(int(np.prod(shape)) for _, shape in _core.nn_param_specs(6, 6, 40))
    paths = [
        deepig.Policy(np.full(size, v, np.float32), 6, 6, {"env_steps": i}, hidden=40).save(
            tmp_path / f"{i}.ckpt"
        )
        for i, v in enumerate((1.0, 3.0))
    ]
    avg = average(paths)
    assert avg.hidden == 40
    np.testing.assert_allclose(avg.params, 2.0)
    other = sum(int(np.prod(shape)) for _, shape in _core.nn_param_specs(6, 6, 41))
    paths.append(deepig.Policy(np.zeros(other, np.float32), 6, 6, hidden=41).save(tmp_path / "x"))
    with pytest.raises(ValueError, match="different sizes"):
        average(paths)


def test_average_refuses_networks_of_different_sizes(tmp_path):
    """Checkpoints of different observation sizes cannot be averaged: a ValueError."""
    a = _policy(1.0, 1).save(tmp_path / "a.ckpt")
    b = _policy(1.0, 2, 8, 8).save(tmp_path / "b.ckpt")
    with pytest.raises(ValueError, match="different sizes"):
        average([a, b])
    with pytest.raises(ValueError, match="at least one"):
        average([])


def test_widened_network_computes_what_the_original_did(tmp_path):
    """tools/widen_network.py: an LSTM of 40 units widened to 72 gives the same values,
    log-probabilities and (old units') LSTM state over six recurrent steps; the new units
    are drawn (they are live) but nothing reads them yet; the result saves and loads at
    its new size and records where it came from."""
    from widen_network import widen

    rng = np.random.default_rng(2)
    params = deepig.nn_init(4, 42, 42, 40)
    params = params + rng.normal(0.0, 0.05, params.shape).astype(np.float32)
    small = deepig.Policy(params, metadata={"name": "small"}, hidden=40)
    wide = widen(small, 72, seed=3)
    assert (wide.hidden, small.hidden) == (72, 40)
    assert wide.metadata["widened_from"] == [{"hidden": 40, "seed": 3}]
    assert widen(wide, 80, seed=4).metadata["widened_from"][-1] == {"hidden": 72, "seed": 4}
    named = wide.named_params()
    w_hh = named["lstm.weight_hh"].reshape(4, 72, 72)
    assert not w_hh[:, :40, 40:].any() and w_hh[:, 40:, :].any()
    assert not named["actor_linear.weight"][:, 40:].any()
    assert not named["critic_linear.weight"][:, 40:].any()
    s_small, s_wide = small.initial_state(8), wide.initial_state(8)
    for _ in range(6):
        obs = rng.random((8, 1, 42, 42), dtype=np.float32)
        a, b = small.evaluate_outputs(obs, s_small), wide.evaluate_outputs(obs, s_wide)
        np.testing.assert_allclose(b["log_probs"], a["log_probs"], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(b["value"], a["value"], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(b["h"][:, :40], a["h"], rtol=1e-5, atol=1e-6)
        assert np.abs(b["h"][:, 40:]).max() > 1e-3  # the new units carry a signal
        s_small, s_wide = (a["h"], a["c"]), (b["h"], b["c"])
    from widen_network import new_unit_use

    use = new_unit_use(wide, 40, episodes=1)  # nothing reads the new units yet
    assert use["logit_spread_new"] == 0.0 and use["greedy_changed"] == 0.0
    assert use["logit_spread_old"] > 0.0 and use["robot_steps"] == wide.env_config().nt
    back = deepig.Policy.load(wide.save(tmp_path / "wide.ckpt"))
    assert back.hidden == 72 and np.array_equal(back.params, wide.params)
    with pytest.raises(ValueError, match="hidden"):
        widen(small, 39)


def test_a_widened_network_trains_at_its_new_size(tmp_path):
    """Resuming a widened checkpoint trains the wide network (its size is taken from the
    checkpoint) and grows the heads' weights from the new units away from zero; asking
    the resumed run for another size is a ValueError naming hidden."""
    from widen_network import widen

    path = widen(deepig.Policy(deepig.nn_init(1, 42, 42, 16), hidden=16), 24).save(
        tmp_path / "w.ckpt"
    )
    trainer = deepig.Trainer(
        task="boxes", robots=1, resume=path, agent_steps=3000, threads=1, units=2, eval_episodes=1
    )
    policy = trainer.train()
    assert policy.hidden == 24
    assert np.abs(policy.named_params()["actor_linear.weight"][:, 16:]).max() > 0
    with pytest.raises(ValueError, match="hidden: the checkpoint's LSTM has 24 units"):
        deepig.Trainer(task="boxes", robots=1, resume=path, agent_steps=100, hidden=256)


def test_widened_filters_compute_what_the_original_did(tmp_path):
    """tools/widen_network.py --channels: convolutions of 32 filters widened to 48 give
    the same values, log-probabilities and LSTM state over six recurrent steps; the new
    filters are drawn but nothing reads them (the next layers' weights on them and the
    LSTM's on their features are zero); it saves and loads at its new size; a resumed run
    trains it at that size and grows the LSTM's weights on the new features, and asking it
    for another count is a ValueError naming channels."""
    from widen_network import widen_channels

    rng = np.random.default_rng(5)
    params = deepig.nn_init(6, 42, 42, 40)
    params = params + rng.normal(0.0, 0.05, params.shape).astype(np.float32)
    small = deepig.Policy(params, hidden=40)
    wide = widen_channels(small, 48, seed=2)
    assert (wide.channels, wide.hidden) == (48, 40)
    assert wide.metadata["widened_from"] == [{"channels": 32, "seed": 2}]
    named = wide.named_params()
    assert named["conv1.weight"][32:].any() and not named["conv1.bias"][32:].any()
    assert not named["conv2.weight"][:32, 32:].any() and named["conv2.weight"][32:].any()
    assert not named["lstm.weight_ih"][:, 32 * 9 :].any()
    s_small, s_wide = small.initial_state(8), wide.initial_state(8)
    for _ in range(6):
        obs = rng.random((8, 1, 42, 42), dtype=np.float32)
        a, b = small.evaluate_outputs(obs, s_small), wide.evaluate_outputs(obs, s_wide)
        np.testing.assert_allclose(b["log_probs"], a["log_probs"], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(b["value"], a["value"], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(b["h"], a["h"], rtol=1e-5, atol=1e-6)
        s_small, s_wide = (a["h"], a["c"]), (b["h"], b["c"])
    path = wide.save(tmp_path / "wide.ckpt")
    back = deepig.Policy.load(path)
    assert back.channels == 48 and np.array_equal(back.params, wide.params)
    with pytest.raises(ValueError, match="channels"):
        widen_channels(small, 31)
    # From one filter, whose second layer also has one input channel.
    one = deepig.Policy(deepig.nn_init(3, 42, 42, 40, 1), hidden=40, channels=1)
    three = widen_channels(one, 3, seed=1)
    assert three.named_params()["conv2.weight"].shape == (3, 3, 3, 3)
    obs = rng.random((4, 1, 42, 42), dtype=np.float32)
    a = one.evaluate_outputs(obs, one.initial_state(4))
    b = three.evaluate_outputs(obs, three.initial_state(4))
    np.testing.assert_allclose(b["log_probs"], a["log_probs"], rtol=1e-5, atol=1e-6)
    trainer = deepig.Trainer(
        task="boxes", robots=1, resume=path, agent_steps=3000, threads=1, units=2, eval_episodes=1
    )
    trained = trainer.train()
    assert trained.channels == 48
    assert np.abs(trained.named_params()["lstm.weight_ih"][:, 32 * 9 :]).max() > 0
    with pytest.raises(ValueError, match="channels: the checkpoint's convolutions have 48"):
        deepig.Trainer(task="boxes", robots=1, resume=path, agent_steps=100, channels=32)


# --- tools/informed_planners.py -------------------------------------------------------


def _box_model() -> informed_planners.BoxModel:
    prior = np.full((5, 5), 0.2)
    prior[2, 3] = 0.5
    return informed_planners.BoxModel(
        prior=prior, p_next_to_box=0.7, floor_ratio=0.4, box_sq=9.0, phi=-0.5
    )


def test_informed_cell_model_matches_hand_computed_values():
    model = _box_model()
    meas = np.zeros((5, 5), bool)
    vals = np.zeros((5, 5))
    meas[2, 2], vals[2, 2] = True, 3.0  # a box cell, height 3
    meas[1, 3] = True  # a floor cell
    # (2, 3): next to the box (and to the floor cell): the box wins, with its height.
    assert model.cell(meas, vals, 2, 3) == (0.7, 3.5**2)
    # (0, 3): one floor neighbour: 0.2 x 0.4, the mean box's (h - phi)^2.
    p, sq = model.cell(meas, vals, 0, 3)
    assert p == pytest.approx(0.08) and sq == 9.0
    # (4, 4): nothing measured around: the position prior.
    assert model.cell(meas, vals, 4, 4) == (0.2, 9.0)
    assert model.value(0.7, 12.25) == pytest.approx(0.7 * 12.25 + 0.3 * 0.25)
    v, cells = model.values(meas, vals)
    assert v[2, 2] == 0 and v[1, 3] == 0 and len(cells) == 23
    assert v[2, 3] == pytest.approx(model.value(0.7, 12.25))


def test_informed_fit_counts_the_fields_it_was_given():
    from deepig.datasets import task_fields

    config = deepig.make_config(**task_fields("boxes"), num_robots=1)
    model = informed_planners.fit(config, 40, 123)
    world = _core.World(config)
    raised = []
    for i in range(40):
        world.reset(123 + i)
        raised.append(np.asarray(world.field) > 0)
    assert model.prior.mean() == pytest.approx(np.mean(raised), abs=1e-3)
    # Boxes lie fully inside the grid: corners are raised less often than the centre.
    assert model.prior[0, 0] < model.prior[4:6, 4:6].mean()
    # The conditionals by explicit loops over every pair of 4-neighbours.
    box_pairs = floor_nb = box_next_to_floor = box_next_to_box = 0
    for f in raised:
        for r in range(10):
            for c in range(10):
                for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
                    rr, cc = r + dr, c + dc
                    if not (0 <= rr < 10 and 0 <= cc < 10):
                        continue
                    if f[rr, cc]:
                        box_pairs += 1
                        box_next_to_box += int(f[r, c])
                    else:
                        floor_nb += 1
                        box_next_to_floor += int(f[r, c])
    assert model.p_next_to_box == pytest.approx(box_next_to_box / box_pairs)
    assert model.floor_ratio == pytest.approx(box_next_to_floor / floor_nb / np.mean(raised))
    assert 0 < model.floor_ratio < 1 < model.p_next_to_box / model.prior.mean()


def test_informed_planners_follow_a_found_box():
    config = deepig.make_config(rows=5, cols=5, num_robots=1, nt=10, scale_with_grid=False)
    field = np.zeros((5, 5))
    field[1, 3] = field[2, 3] = 3.0
    world = _core.World(config)
    world.reset_to(field, [[1, 3]])  # on the box
    world.step(np.array([1], np.int32))  # left, to (1, 2): floor
    world.step(np.array([2], np.int32))  # down, to (2, 2): floor
    assert np.asarray(world.counts)[1, 3] > 0
    dist = informed_planners._distances(5, 5)
    # From (2, 2) only (2, 3), right, lies next to the measured box; up was measured.
    for act in (
        informed_planners.greedy(_box_model(), 0.7),
        informed_planners.greedy(_box_model(), 0.7, step_as_target=False),
        informed_planners.expectimax(_box_model(), 2, 0.8),
    ):
        assert act(world, dist) == 3


def test_greedy_moves_lists_every_tied_best_move_and_greedy_takes_the_first() -> None:
    """At the centre of a fresh 5 x 5 grid every move is worth the same by symmetry: the
    rule's best moves are all four, in action order, and the planner takes the first."""
    config = deepig.make_config(rows=5, cols=5, num_robots=1, nt=10, scale_with_grid=False)
    world = _core.World(config)
    world.reset_to(np.zeros((5, 5)), [[2, 2]])
    dist = informed_planners._distances(5, 5)
    model = informed_planners.BoxModel(  # a uniform prior: no cell stands out
        prior=np.full((5, 5), 0.2), p_next_to_box=0.7, floor_ratio=0.4, box_sq=9.0, phi=-0.5
    )
    for step in (True, False):
        best = informed_planners.greedy_moves(model, 0.7, step_as_target=step)(world, dist)
        assert best == [0, 1, 2, 3]
        assert informed_planners.greedy(model, 0.7, step_as_target=step)(world, dist) == 0


def _expectimax_by_enumeration(
    model: informed_planners.BoxModel,
    meas: np.ndarray,
    vals: np.ndarray,
    pos: int,
    depth: int,
    gamma: float,
    dist: np.ndarray,
) -> dict[int, float]:
    """Each first move's value by the definition, recomputing every cell's statistics
    from a copied state at every node (no incremental updates, nothing restored)."""
    rows, cols = meas.shape

    def leaf(meas: np.ndarray, vals: np.ndarray, pos: int) -> float:
        v, _ = model.values(meas, vals)
        d = dist[pos].astype(float)
        return float((v.ravel() * np.where(d > 0, gamma ** (d - 1), 0.0)).max())

    def moves(meas: np.ndarray, vals: np.ndarray, pos: int, left: int) -> dict[int, float]:
        out = {}
        r0, c0 = divmod(pos, cols)
        for a in range(4):
            r1, c1 = r0 + informed_planners.DR[a], c0 + informed_planners.DC[a]
            if not (0 <= r1 < rows and 0 <= c1 < cols):
                continue
            nxt = r1 * cols + c1
            if meas[r1, c1]:
                out[a] = gamma * node(meas, vals, nxt, left - 1)
                continue
            p, box_sq = model.cell(meas, vals, r1, c1)
            total = 0.0
            for h, weight in ((np.sqrt(box_sq) + model.phi, p), (0.0, 1.0 - p)):
                m2, v2 = meas.copy(), vals.copy()
                m2[r1, c1], v2[r1, c1] = True, h
                total += weight * ((h - model.phi) ** 2 + gamma * node(m2, v2, nxt, left - 1))
            out[a] = total
        return out

    def node(meas: np.ndarray, vals: np.ndarray, pos: int, left: int) -> float:
        return leaf(meas, vals, pos) if left == 0 else max(moves(meas, vals, pos, left).values())

    return moves(meas, vals, pos, depth)


def test_expectimax_picks_a_best_move_of_the_enumerated_tree():
    """On random partly measured states, the incremental search's move is a best first
    move of the tree enumerated from scratch (depths 1-3)."""
    rng = np.random.default_rng(5)
    model = _box_model()
    dist = informed_planners._distances(5, 5)
    separated = 0
    for trial in range(24):
        meas = rng.random((5, 5)) < 0.4
        vals = np.where(meas & (rng.random((5, 5)) < 0.3), rng.uniform(1.0, 4.0, (5, 5)), 0.0)
        r, c = (int(x) for x in rng.integers(0, 5, 2))
        meas[r, c] = True
        world = SimpleNamespace(
            counts=meas.astype(np.int32), measured_means=vals, positions=[[r, c]]
        )
        depth, gamma = 1 + trial % 3, (0.6, 0.9)[trial % 2]
        choice = informed_planners.expectimax(model, depth, gamma)(world, dist)
        values = _expectimax_by_enumeration(model, meas, vals, r * 5 + c, depth, gamma, dist)
        best = max(values.values())
        assert values[choice] >= best - 1e-5 * abs(best), (trial, choice, values)
        separated += int(best - min(values.values()) > 0.05 * abs(best))
    assert separated >= 12  # the moves' values differ: the check can tell them apart


def test_informed_run_matches_the_cpp_evaluator():
    """tools' episode loop (``run``) gives the C++ evaluator's NRMSE curves, AUC,
    coverage and first full-coverage step for the same planner on the same seeds."""
    from deepig.datasets import task_fields

    config = deepig.make_config(**task_fields("boxes"), num_robots=1)
    planner = deepig.planners.make("meander").core(config)

    def act(world: _core.World, dist: np.ndarray) -> int:
        if world.t == 0:
            planner.reset(world)
        return int(planner.act(world)[0])

    mine = informed_planners.run("meander", act, config, 4, 77)
    ref = planner.clone().evaluate(list(range(77, 81)))
    np.testing.assert_allclose(mine.nrmse, ref["nrmse"], rtol=1e-6)
    np.testing.assert_allclose(mine.auc, ref["auc"], rtol=1e-9)
    np.testing.assert_allclose(mine.coverage, ref["coverage"])
    np.testing.assert_array_equal(mine.cover_step, ref["cover_step"])


# --- tools/greedy_returns.py ----------------------------------------------------------


def test_discounted_returns_by_hand():
    r = np.array([1.0, 0.0, 2.0, -1.0])
    expected = [1 + 0.5**2 * 2 - 0.5**3, 0.5 * 2 - 0.5**2, 2 - 0.5, -1.0]
    np.testing.assert_allclose(greedy_returns.discounted_returns(r, 0.5), expected)
    np.testing.assert_allclose(greedy_returns.discounted_returns(r, 0.0), r)


def test_greedy_returns_agree_with_the_evaluator_and_with_their_definitions():
    agent = "pretrained:boxes-n1"
    ev = deepig.evaluate([agent], task="boxes", robots=1, episodes=3, seed=11)
    plain = greedy_returns.rollouts(agent, 3, 11, 0.0, True, {"coverage_bonus": 0.0})
    # The AUC through the Python loop equals the C++ evaluator's on the same episodes.
    np.testing.assert_allclose(plain["auc"], ev["boxes-n1"].auc, rtol=1e-9)
    # gamma 0: the return is the reward.
    np.testing.assert_allclose(plain["mean_return"], plain["reward"], rtol=1e-12)
    paid = greedy_returns.rollouts(agent, 3, 11, 0.9, True, {"coverage_bonus": 0.01})
    # The bonus is paid once per newly measured cell, on top of the same information.
    np.testing.assert_allclose(paid["info_reward"], plain["reward"], rtol=1e-6)  # float32 rewards
    assert np.all(paid["reward"] > plain["reward"])
    assert np.all(paid["mean_return"] > paid["reward"])
    with pytest.raises(ValueError, match="auc_weighted_reward"):
        greedy_returns.rollouts(agent, 1, 11, 0.9, True, {"auc_weighted_reward": True})


def test_numpy_posterior_keeps_measurements_and_spans_a_seen_box():
    # The NumPy prototype of the posterior planner's sampler (the C++ one is checked
    # against rejection from the generator in box_posterior_test): two cells at one
    # height imply a box over the cells between them, stopping above a floor cell.
    config = deepig.make_config(generator="boxes", num_robots=1)
    post = posterior_planner.BoxPosterior(config)
    meas = np.zeros(100, dtype=bool)
    vals = np.zeros(100)
    meas[[22, 24, 33]] = True
    vals[[22, 24]] = 3.0
    fields = post.sample(meas, vals, 200, np.random.default_rng(0))
    assert (fields[:, 23] >= 3.0).all() and (fields >= 0).all()
    # A box of height 3 over row 3 would cover the floor cell 33.
    assert (fields[:, 32] != 3.0).all() and (fields[:, 34] != 3.0).all()
    # With nothing measured its cells are boxes about as often as the generator's.
    prior = post.sample(np.zeros(100, dtype=bool), np.zeros(100), 3000, np.random.default_rng(1))
    world = _core.World(config)
    made = []
    for i in range(3000):
        world.reset(40_000 + i)
        made.append(np.asarray(world.field).ravel() > 0)
    assert abs((prior > 0).mean() - np.mean(made)) < 0.01


def test_teacher_agreement_of_a_deterministic_planner_is_one():
    states, self_agree, agree = teacher_agreement.agreement(
        "pretrained:boxes-n1", "meander", 64, 2, 5
    )
    assert states > 100 and self_agree == 1.0 and 0.0 <= agree < 1.0


def test_capacity_study_records_the_agents_greedy_states_and_fits_on_them(tmp_path):
    """collect stores the agent's greedy states with both planner copies' moves, fit
    trains on copy 1 over the first episodes and scores on the rest, and a fitted
    network acts by its highest logit."""
    pytest.importorskip("torch")
    import capacity_study
    import torch
    from compare_agents import greedy_states

    out = tmp_path / "states.npz"
    capacity_study.collect("pretrained:boxes-n1", 2, 5, 4, out)
    data = np.load(out)
    config, visits = greedy_states("pretrained:boxes-n1", 2, 5)
    first = deepig.planners.make("posterior", seed=11, samples=4).core(config)
    second = deepig.planners.make("posterior", seed=22, samples=4).core(config)
    expected = []
    for t, w, a in visits:
        obs = np.round(np.asarray(w.observations())[0, 0] * 255)
        moves = (int(np.asarray(first.act(w))[0]), int(np.asarray(second.act(w))[0]))
        expected.append((t, obs, a, moves))
    assert len(expected) == len(data["obs"]) > 100
    assert [a for _, _, a, _ in expected] == data["agent"].tolist()
    assert [t for t, _, _, _ in expected] == data["step"].tolist()
    assert [m[0] for *_, m in expected] == data["teacher1"].tolist()
    assert [m[1] for *_, m in expected] == data["teacher2"].tolist()
    np.testing.assert_array_equal(np.stack([o for _, o, _, _ in expected]), data["obs"])
    # Episode 0 up to the second episode's first step, then episode 1.
    starts = np.flatnonzero(data["step"] == 0)
    assert starts.tolist() == [0, starts[1]] and starts[1] > 0
    assert data["episode"].tolist() == [0] * starts[1] + [1] * (len(data["obs"]) - starts[1])

    result = capacity_study.fit(out, "paper", 1, 64, 1e-3, tmp_path / "m.pt", 0)
    train, test = capacity_study.split(data)
    np.testing.assert_array_equal(train, data["episode"] == 0)
    np.testing.assert_array_equal(test, data["episode"] == 1)
    assert result["train_states"] == int(train.sum()) and result["test_states"] == int(test.sum())
    assert result["agent_teacher2"] == pytest.approx(
        np.mean(data["agent"][test] == data["teacher2"][test])
    )
    # The fitted network acts by its highest logit, per robot, and the reported test
    # agreements are its moves' on the test episode.
    model = capacity_study.make_model("paper")
    model.load_state_dict(torch.load(tmp_path / "m.pt"))
    model.eval()
    with torch.no_grad():
        pred = model(torch.from_numpy(data["obs"][test]).unsqueeze(1).float() / 255).argmax(1)
    assert result["test_teacher1"] == pytest.approx(np.mean(pred.numpy() == data["teacher1"][test]))
    assert result["test_teacher2"] == pytest.approx(np.mean(pred.numpy() == data["teacher2"][test]))
    agent = capacity_study.TorchAgent(model)
    obs = data["obs"][:6].astype(np.float32).reshape(3, 2, 1, 42, 42) / 255
    moves, state = agent.act(obs, agent.initial_state(3, 2))
    with torch.no_grad():
        logits = model(torch.from_numpy(obs.reshape(6, 1, 42, 42)))
    assert state is None and moves.shape == (3, 2)
    assert moves.reshape(-1).tolist() == logits.argmax(1).tolist()
    with pytest.raises(ValueError, match="batch"):
        capacity_study.fit(out, "paper", 1, 10**6, 1e-3, tmp_path / "n.pt", 0)

"""The rank-order collision shield (docs/semantics.md, "Collision shield").

A plain NumPy re-implementation of the rule is compared with the C++ one on drawn
worlds, positions, policies and actions; evaluations with the shield on do not collide;
bad input raises and names the parameter.
"""

from __future__ import annotations

import math

import deepig
import numpy as np
import pytest
from deepig import _core
from hypothesis import given, settings
from hypothesis import strategies as st

MOVES = [(-1, 0), (0, -1), (1, 0), (0, 1)]  # up, left, down, right (the spec's order)


def reference_shield(
    positions: np.ndarray, log_probs: np.ndarray, actions: np.ndarray,
    rows: int, cols: int, delta: float, eta: float, rule: str = "intent",
) -> np.ndarray:
    """The spec's rule, greedy, written from docs/semantics.md: a lower-indexed robot
    claims the cell it moves to (intent) or every cell it can reach (positions). Under
    the positions rule a robot with no clear move samples its action from pi (a draw
    this reference does not replay): its entry is -1."""

    def target(p: np.ndarray, a: int) -> tuple[int, int]:
        r, c = int(p[0]) + MOVES[a][0], int(p[1]) + MOVES[a][1]
        return (r, c) if 0 <= r < rows and 0 <= c < cols else (int(p[0]), int(p[1]))

    def clear(cell: tuple[int, int], claimed: list[tuple[int, int]]) -> bool:
        return all(delta * math.hypot(cell[0] - q[0], cell[1] - q[1]) > eta for q in claimed)

    out = actions.copy()
    claimed: list[tuple[int, int]] = []
    for m in range(len(positions)):
        if not clear(target(positions[m], out[m]), claimed):
            ok = [a for a in range(4) if clear(target(positions[m], a), claimed)]
            if ok:
                out[m] = max(ok, key=lambda a: (log_probs[m, a], -a))
            elif rule == "positions":
                out[m] = -1
        if rule == "intent":
            claimed.append(target(positions[m], out[m]))
        else:
            claimed.extend(target(positions[m], a) for a in range(4))
    return out


@settings(max_examples=150, deadline=None)
@given(
    robots=st.integers(1, 6),
    side=st.integers(2, 6),
    eta=st.sampled_from([0.0, 1.0, 2.0]),
    seed=st.integers(0, 2**32 - 1),
    uniform=st.booleans(),
    rule=st.sampled_from(["intent", "positions"]),
)
def test_matches_the_numpy_reference(
    robots: int, side: int, eta: float, seed: int, uniform: bool, rule: str
) -> None:
    robots = min(robots, side * side)
    world = deepig.World(deepig.make_config(rows=side, cols=side, num_robots=robots, eta=eta,
                                            nt=5))
    world.reset(seed)
    rng = np.random.default_rng(seed)
    # Uniform policies make every replacement a tie (the first clear action wins).
    logits = np.zeros((robots, 4), np.float32) if uniform else rng.normal(size=(robots, 4))
    logits = logits.astype(np.float32)
    log_probs = logits - np.log(np.exp(logits).sum(axis=1, keepdims=True))
    actions = rng.integers(0, 4, size=robots).astype(np.int32)
    before = actions.copy()
    got = _core.shield_actions(world, log_probs, actions, True, 0, rule)
    want = reference_shield(np.asarray(world.positions), log_probs, actions, side, side, 1.0,
                            eta, rule)
    # The positions rule's claims do not depend on the actions taken, so a robot that
    # sampled leaves every other robot's outcome as the reference says.
    drawn = want < 0
    np.testing.assert_array_equal(got[~drawn], want[~drawn])
    assert ((got >= 0) & (got < 4)).all()
    assert got.dtype == np.int32
    np.testing.assert_array_equal(actions, before)  # the input is not changed in place


def test_shielded_shipped_agents_do_not_collide() -> None:
    policy = deepig.pretrained("boxes", robots=4)
    ev = deepig.evaluate(
        {"plain": policy, "shielded": policy.with_shield()}, robots=4, episodes=150,
        seed=7_000_000_000,
    )
    assert ev["plain"].collision_rate > 0  # the learned policy alone collides
    assert ev["shielded"].collision_rate == 0
    assert ev["shielded"].info["shield"] and not ev["plain"].info["shield"]
    # shield= overrides every policy's own setting, both ways.
    both = deepig.evaluate({"a": policy, "b": policy.with_shield()}, robots=4, episodes=150,
                           seed=7_000_000_000, shield=False)
    np.testing.assert_array_equal(both["a"].auc, both["b"].auc)
    np.testing.assert_array_equal(both["a"].auc, ev["plain"].auc)
    # Policy.evaluate, sampled: also collision-free with the shield.
    sampled = policy.with_shield().evaluate(episodes=60, task="boxes", num_robots=4,
                                            greedy=False)
    assert sampled["collision_rate"] == 0


def test_positions_rule_evaluations_labels_and_act() -> None:
    """The decentralised rule: the method name NAME+shield:positions, shield_rule=,
    labels, info, save/load and Policy.act agree with the C++ evaluator."""
    policy = deepig.pretrained("boxes", robots=4)
    ev = deepig.evaluate(["pretrained:boxes-n4", "pretrained:boxes-n4+shield:positions",
                          "pretrained:boxes-n4+shield"], robots=4, episodes=100,
                         seed=7_000_000_000)
    plain, pos, intent = ev.names
    assert pos.endswith(" + shield (positions)") and intent.endswith(" + shield")
    assert ev[plain].collision_rate > 0 and ev[pos].collision_rate == 0
    assert ev[pos].info["shield_rule"] == "positions" and "shield_rule" not in ev[plain].info
    assert not np.array_equal(ev[pos].auc, ev[intent].auc)  # the rules differ
    # shield_rule= shields every policy with that rule (shield left at None).
    again = deepig.evaluate({"p": policy}, robots=4, episodes=100, seed=7_000_000_000,
                            shield_rule="positions")
    np.testing.assert_array_equal(again["p"].auc, ev[pos].auc)
    shielded = policy.with_shield(rule="positions")
    assert shielded.shield and shielded.shield_rule == "positions"
    assert shielded.with_shield(False).metadata["name"] == policy.metadata["name"]
    assert shielded.with_shield(rule="intent").metadata["name"].endswith(" + shield")
    assert policy.shield_rule == "intent"  # the original is untouched
    cfg = policy.env_config("boxes", num_robots=4)
    seeds = [7_000_000_000 + i for i in range(3)]
    batch = _core.evaluate_policy_episodes(shielded.core, cfg, seeds, True, 0, 1, None, True,
                                           "positions")
    for i, s in enumerate(seeds):
        world = deepig.World(cfg)
        world.reset(s)
        state = shielded.initial_state(4)
        while not world.truncated:
            actions, state = shielded.act(world.observations(), state, world=world)
            world.step(np.asarray(actions, np.int32))
        assert world.auc == pytest.approx(batch["auc"][i], rel=1e-12)
    # Policy.evaluate passes the rule on: it equals the core evaluator with "positions"
    # and differs from the intent rule.
    held_out = list(range(1_000_000_007, 1_000_000_007 + 20))
    core = _core.evaluate_policy(shielded.core, cfg, held_out, True, 0, True, "positions")
    got = shielded.evaluate(episodes=20, num_robots=4)
    np.testing.assert_array_equal(got["auc"], core["auc"])
    intent = shielded.with_shield(rule="intent").evaluate(episodes=20, num_robots=4)
    assert not np.array_equal(got["auc"], intent["auc"])


def test_positions_rule_survives_save_and_load(tmp_path) -> None:
    policy = deepig.pretrained("boxes", robots=2).with_shield(rule="positions")
    loaded = deepig.Policy.load(policy.save(tmp_path / "p.ckpt"))
    assert loaded.shield and loaded.shield_rule == "positions"
    p = deepig.pretrained("boxes", robots=2)
    p.shield_rule = "positions"
    assert p.metadata["shield_rule"] == "positions" and not p.shield


def test_bad_shield_rule_is_refused_by_name() -> None:
    policy = deepig.pretrained("boxes", robots=2)
    with pytest.raises(ValueError, match="shield_rule must be one of intent, positions"):
        policy.with_shield(rule="nearest")
    with pytest.raises(ValueError, match="shield_rule"):
        policy.shield_rule = 3  # type: ignore[assignment]
    with pytest.raises(ValueError, match="shield_rule"):
        deepig.evaluate(["meander"], robots=2, episodes=2, shield_rule="all")
    with pytest.raises(ValueError, match="shield_rule must be one of intent, positions; got 'x'"):
        deepig.evaluate(["pretrained:boxes-n2+shield:x"], robots=2, episodes=2)
    with pytest.raises(ValueError, match="shield_rule: set only with the shield on"):
        deepig.evaluate([policy], robots=2, episodes=2, shield=False, shield_rule="positions")
    with pytest.raises(ValueError, match=r"metadata\['shield_rule'\] must be one of"):
        deepig.Policy(policy.params, policy.in_height, policy.in_width,
                      metadata={"shield_rule": "nearest"})
    with pytest.raises(ValueError, match="shield_rule must be one of intent, positions; got"):
        world = deepig.World(deepig.make_config(rows=4, cols=4, num_robots=2))
        world.reset(1)
        _core.shield_actions(world, np.full((2, 4), -np.log(4), np.float32),
                             np.zeros(2, np.int32), True, 0, "all")
    assert policy.shield_rule == "intent"


def test_policy_act_with_a_world_matches_the_evaluator() -> None:
    policy = deepig.pretrained("boxes", robots=4).with_shield()
    plain = policy.with_shield(False)
    # The lab's safety distance (eta = 2 delta) makes the shield step in often.
    cfg = policy.env_config("boxes", num_robots=4, eta=2.0)
    seeds = [7_000_000_000 + i for i in range(4)]
    batch = _core.evaluate_policy_episodes(policy.core, cfg, seeds, True, 0, 1, None, True)
    replaced = 0
    for i, s in enumerate(seeds):
        world = deepig.World(cfg)
        world.reset(s)
        state = policy.initial_state(1, 4)  # a leading batch dimension of 1
        while not world.truncated:
            obs = world.observations()[None]
            unshielded, _ = plain.act(obs, state)
            actions, state = policy.act(obs, state, world=world)
            assert actions.shape == (1, 4)
            replaced += int((actions != unshielded).sum())
            world.step(np.asarray(actions[0], np.int32))
        assert world.auc == pytest.approx(batch["auc"][i], rel=1e-12)
        # At eta = 2 a robot can be boxed in (every move within 2 of a claimed cell).
        assert world.collisions == batch["collisions"][i]
    assert replaced > 0


def test_names_labels_and_bad_input() -> None:
    policy = deepig.pretrained("boxes", robots=2)
    assert not policy.shield
    on = policy.with_shield()
    assert on.shield and on.metadata["name"].endswith(" + shield") and not policy.shield
    assert on.with_shield(False).metadata["name"] == policy.metadata["name"]
    # The shield survives a save and load; a default label says it, shield= included.
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        assert deepig.Policy.load(on.save(f"{d}/p.ckpt")).shield
        assert not deepig.Policy.load(policy.save(f"{d}/q.ckpt")).shield
    forced = deepig.evaluate([policy, "meander"], robots=2, episodes=2, shield=True)
    assert forced.names == ["boxes-n2 + shield", "meander"]
    assert forced["boxes-n2 + shield"].info["shield"]
    unforced = deepig.evaluate({"mine": on}, robots=2, episodes=2, shield=False)
    assert not unforced["mine"].info["shield"]
    ev = deepig.evaluate(["pretrained:boxes-n2", "pretrained:boxes-n2+shield"], robots=2,
                         episodes=3)
    assert ev.names == ["boxes-n2", "boxes-n2 + shield"]
    with pytest.raises(ValueError, match="planners"):
        deepig.evaluate(["meander+shield"], robots=2, episodes=2)
    with pytest.raises(TypeError, match="shield"):
        policy.shield = "yes"  # type: ignore[assignment]
    with pytest.raises(TypeError, match="shield"):
        deepig.evaluate([policy], robots=2, episodes=2, shield=1)  # type: ignore[arg-type]
    world = deepig.World(policy.env_config("boxes", num_robots=2))
    with pytest.raises(ValueError, match="reset"):
        _core.shield_actions(world, np.full((2, 4), -1.386, np.float32), [0, 0])
    world.reset(1)
    state = policy.initial_state(2)
    with pytest.raises(ValueError, match="world"):
        on.act(world.observations(), state)
    with pytest.raises(TypeError, match="world"):
        on.act(world.observations(), state, world="w")  # type: ignore[arg-type]
    lp = np.full((2, 4), -1.386, np.float32)
    with pytest.raises(ValueError, match="log_probs must have shape"):
        _core.shield_actions(world, lp[:1], [0, 0])
    with pytest.raises(ValueError, match="actions"):
        _core.shield_actions(world, lp, [0, 4])
    bad = lp.copy()
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match="log-probabilities"):
        _core.shield_actions(world, bad, [0, 0])


def test_pretrained_with_the_shield() -> None:
    from deepig.shipped import agent_name, available

    assert agent_name("boxes", 4, shield=True) == "boxes-n4-shield"
    for n in (2, 3, 4):
        policy = deepig.pretrained("boxes", robots=n, shield=True)
        assert policy.shield
        if agent_name("boxes", n, shield=True) in available():  # trained through it
            assert policy.metadata["trainer"]["shield"] is True
        else:  # the plain network with the shield on
            assert policy.metadata["name"] == f"boxes-n{n} + shield"
    assert not deepig.pretrained("boxes", robots=4).shield
    with pytest.raises(TypeError, match="shield"):
        deepig.pretrained("boxes", robots=4, shield="yes")  # type: ignore[arg-type]


def test_cli_shield_flag(capsys) -> None:
    from deepig.cli import main

    rc = main(["evaluate", "--methods", "pretrained:boxes-n3", "--robots", "3", "--episodes",
               "20", "--shield"])
    assert rc == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith("| boxes-n3"))
    assert "| 0.0% |" in row
    rc = main(["evaluate", "--methods", "pretrained:boxes-n3", "--robots", "3", "--episodes",
               "20", "--shield-rule", "positions"])
    assert rc == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith("| boxes-n3 + shield (p"))
    assert "| 0.0% |" in row


def test_training_through_the_shield(tmp_path) -> None:
    """shield=True: no training or held-out collisions, the policy acts with the shield,
    the CLI flag reaches the trainer; the default run collides."""
    small = dict(task="boxes", robots=4, agent_steps=6000, threads=1, units=2, eval_episodes=8,
                 rows=6, cols=6, obs_height=16, obs_width=16, progress=False)
    on = deepig.Trainer(shield=True, **small)
    on.train()
    off = deepig.Trainer(**small)
    off.train()
    assert on.rows[-1]["train_collision_rate"] == 0 and on.rows[-1]["collision_rate"] == 0
    assert off.rows[-1]["train_collision_rate"] > 0
    assert on.policy().shield and not off.policy().shield
    assert on.metadata["trainer"]["shield"] is True
    from deepig.cli import main

    rc = main(["train", "--robots", "2", "--agent-steps", "2000", "--threads", "1", "--units",
               "2", "--rows", "6", "--eval-episodes", "2", "--shield", "--shield-penalty",
               "2.5", "--out", str(tmp_path / "run")])
    assert rc == 0
    policy = deepig.Policy.load(tmp_path / "run" / "checkpoint.ckpt")
    assert policy.shield
    assert policy.metadata["trainer"]["shield_penalty"] == 2.5
    with pytest.raises(ValueError, match="shield_penalty.*needs shield=True"):
        deepig.Trainer(shield_penalty=1.0, **small)
    with pytest.warns(UserWarning, match="trained with shield_penalty=2.5"), \
            pytest.warns(UserWarning, match="trained through the collision shield"):
        deepig.Trainer(resume=tmp_path / "run" / "checkpoint.ckpt", **{
            k: v for k, v in small.items() if k not in ("robots", "obs_height", "obs_width")
        }, robots=2)
    with pytest.raises(TypeError, match="shield"):
        deepig.Trainer(shield="on", **small)


def test_training_through_the_positions_rule(tmp_path) -> None:
    """shield_rule="positions": the trainer's rule reaches the worlds (far fewer training
    collisions than without the shield; a robot left with no clear move keeps its own), the
    saved policy acts with it, the CLI flag reaches the trainer, a resumed run that drops it
    warns, and bad rules are refused by name. On the command line --shield-rule implies
    --shield, as for deepig evaluate."""
    small = dict(task="boxes", robots=4, agent_steps=6000, threads=1, units=2, eval_episodes=8,
                 rows=6, cols=6, obs_height=16, obs_width=16, progress=False)
    t = deepig.Trainer(shield=True, shield_rule="positions", **small)
    t.train()
    off = deepig.Trainer(**small)
    off.train()
    assert t.rows[-1]["train_collision_rate"] < 0.1 * off.rows[-1]["train_collision_rate"]
    assert t.policy().shield and t.policy().shield_rule == "positions"
    # The curve's first row evaluates the same initial network: with the other rule the
    # shielded robots take other moves, so it scores otherwise.
    intent = deepig.Trainer(shield=True, **small)
    assert intent.policy().shield_rule == "intent"
    intent.train()
    assert t.rows[0]["mean_auc"] != intent.rows[0]["mean_auc"]
    # Switched back to intent, the rule survives save and load.
    back = t.policy().with_shield(rule="intent")
    assert deepig.Policy.load(back.save(tmp_path / "intent.ckpt")).shield_rule == "intent"
    from deepig.cli import main

    out = tmp_path / "run"
    rc = main(["train", "--robots", "2", "--agent-steps", "2000", "--threads", "1", "--units",
               "2", "--rows", "6", "--eval-episodes", "2", "--shield-rule", "positions",
               "--out", str(out)])  # a rule implies --shield
    assert rc == 0
    policy = deepig.Policy.load(out / "checkpoint.ckpt")
    assert policy.shield and policy.shield_rule == "positions"
    assert policy.metadata["trainer"]["shield_rule"] == "positions"
    resumed = {k: v for k, v in small.items() if k not in ("robots", "obs_height", "obs_width")}
    with pytest.warns(UserWarning, match="trained with shield_rule='positions'"):
        deepig.Trainer(resume=out / "checkpoint.ckpt", shield=True, robots=2, **resumed)
    with pytest.raises(ValueError, match="shield_rule.*needs shield=True"):
        deepig.Trainer(shield_rule="positions", **small)
    with pytest.raises(ValueError, match="shield_rule must be one of intent, positions"):
        deepig.Trainer(shield=True, shield_rule="nearest", **small)
    with pytest.raises(ValueError, match="shield_rule"):
        deepig.Trainer(shield=True, shield_rule=3, **small)

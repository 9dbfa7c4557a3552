"""Widens a trained network's LSTM or convolutions without changing what it computes
(Net2Net-style).

    python tools/widen_network.py python/deepig/agents/boxes-n1.ckpt --hidden 512 \
        --out runs/s12/boxes-n1-h512.ckpt
    python tools/widen_network.py python/deepig/agents/boxes-n1.ckpt --channels 64 \
        --out runs/s21/boxes-n1-c64.ckpt
    deepig train --task boxes --robots 1 --resume runs/s12/boxes-n1-h512.ckpt ...
    python tools/widen_network.py RUN/checkpoint.ckpt --use 256   # are the new units used?

The new LSTM units get incoming weights drawn as at initialisation (so they carry a
signal from the first step) and zero outgoing weights: nothing reads them yet, neither
the old units (their recurrent weights from the new units are zero) nor the policy and
value heads. The widened network's actions, values and log-probabilities therefore equal
the original's on every input, and training then grows the outgoing weights from zero.
Likewise for the convolutions (``--channels``): each layer's new filters get weights drawn
as at initialisation and zero biases, and what reads them (the next layer's weights on
the new input channels, the LSTM's input weights on the new features) is zero.
This is how RESULTS.md's learning study (section 22) asks whether the network's size
holds an agent at its plateau without starting it again from scratch (docs/training.md,
"Network size").
Writes a policy-only checkpoint: Adam restarts from zero moments on resume, and the
checkpoint's counters (updates, agent-steps, wall time) start at 0 like every policy-only
checkpoint's, while its metadata keeps the source's; ``metadata["widened_from"]`` lists
each widening (the size before it and the seed).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from deepig import Policy, World
from deepig._checks import check_int, check_seed
from deepig.policy import MAX_CHANNELS, MAX_HIDDEN

# The LSTM's four gates, in PyTorch's order (input, forget, cell, output), are the row
# blocks of weight_ih, weight_hh and the biases.
_GATES = 4


def widen(policy: Policy, hidden: int, seed: int = 0) -> Policy:
    """``policy`` with an LSTM of ``hidden`` units (at least its own) that computes the
    same outputs; the new units' incoming weights are drawn U(+-1/sqrt(hidden)) from
    ``seed``, their outgoing weights and biases are zero."""
    if not isinstance(policy, Policy):
        raise TypeError(f"policy must be a deepig.Policy, got {type(policy).__name__}")
    old = policy.hidden
    hidden = check_int("hidden", hidden, old, MAX_HIDDEN)
    rng = np.random.default_rng(check_seed("seed", seed))
    bound = 1.0 / np.sqrt(hidden)
    src = policy.named_params()
    out: dict[str, np.ndarray] = {}
    for name, w in src.items():
        if name == "lstm.weight_ih":  # (4 old, feature) -> (4 new, feature)
            new = rng.uniform(-bound, bound, (_GATES, hidden, w.shape[1]))
            new[:, :old] = w.reshape(_GATES, old, -1)
            out[name] = new.reshape(_GATES * hidden, -1)
        elif name == "lstm.weight_hh":  # (4 old, old) -> (4 new, new)
            new = rng.uniform(-bound, bound, (_GATES, hidden, hidden))
            new[:, :old, :old] = w.reshape(_GATES, old, old)
            new[:, :old, old:] = 0.0  # the old units do not read the new ones
            out[name] = new.reshape(_GATES * hidden, hidden)
        elif name in ("lstm.bias_ih", "lstm.bias_hh"):  # (4 old) -> (4 new), new ones 0
            new = np.zeros((_GATES, hidden))
            new[:, :old] = w.reshape(_GATES, old)
            out[name] = new.reshape(-1)
        elif name in ("critic_linear.weight", "actor_linear.weight"):  # (k, old) -> (k, new)
            new = np.zeros((w.shape[0], hidden))
            new[:, :old] = w
            out[name] = new
        else:  # the convolutions and the heads' biases
            out[name] = w
    return _widened(policy, out, "hidden", old, hidden, seed)


def _widened(
    policy: Policy, params: dict[str, np.ndarray], key: str, old: int, new: int, seed: int
) -> Policy:
    """The policy of the widened ``params`` (by name, in order), ``key`` (``hidden`` or
    ``channels``) grown from ``old`` to ``new``: the size it was trained at is history now,
    and each widening is recorded in turn in ``metadata["widened_from"]``."""
    flat = np.concatenate([v.astype(np.float32).ravel() for v in params.values()])
    metadata = dict(policy.metadata)
    if isinstance(metadata.get("trainer"), dict) and key in metadata["trainer"]:
        metadata["trainer"] = {**metadata["trainer"], key: new}
    history = metadata.get("widened_from")
    history = list(history) if isinstance(history, list) else []
    metadata["widened_from"] = [*history, {key: old, "seed": int(seed)}]
    size = {"hidden": policy.hidden, "channels": policy.channels, key: new}
    return Policy(flat, policy.in_height, policy.in_width, metadata, **size)


def widen_channels(policy: Policy, channels: int, seed: int = 0) -> Policy:
    """``policy`` with ``channels`` filters (at least its own) in every convolution layer,
    computing the same outputs: the new filters' weights are drawn U(+-sqrt(6 / (fan_in +
    fan_out))) from ``seed`` (the reference initialisation's bound), their biases and every
    weight that reads them are zero."""
    if not isinstance(policy, Policy):
        raise TypeError(f"policy must be a deepig.Policy, got {type(policy).__name__}")
    old = policy.channels
    channels = check_int("channels", channels, old, MAX_CHANNELS)
    rng = np.random.default_rng(check_seed("seed", seed))
    out: dict[str, np.ndarray] = {}
    for name, w in policy.named_params().items():
        if name.startswith("conv") and name.endswith(".weight"):  # (old, in, 3, 3)
            inputs = 1 if name == "conv1.weight" else channels
            bound = np.sqrt(6.0 / (9 * inputs + 9 * channels))
            new = rng.uniform(-bound, bound, (channels, inputs, 3, 3))
            new[:old, : w.shape[1]] = w
            new[:old, w.shape[1] :] = 0.0  # the old filters do not read the new channels
            out[name] = new
        elif name.startswith("conv") and name.endswith(".bias"):
            out[name] = np.concatenate([w, np.zeros(channels - old)])
        elif name == "lstm.weight_ih":  # (4 hidden, old x h x w) -> (4 hidden, new x h x w)
            plane = w.shape[1] // old  # features are channel-major, as PyTorch flattens
            new = np.zeros((w.shape[0], channels * plane))
            new[:, : old * plane] = w
            out[name] = new
        else:
            out[name] = w
    return _widened(policy, out, "channels", old, channels, seed)


def new_unit_use(
    policy: Policy, old: int, episodes: int = 20, seed: int = 7_000_000_000
) -> dict[str, float]:
    """How much a widened network's units beyond the first ``old`` act on its policy, over
    greedy episodes of its own task (seeds ``seed + i``): the mean spread over the four
    moves of the logits' part from the old units and from the new ones, and the share of
    steps whose greedy move the new units' part changes."""
    if not isinstance(policy, Policy):
        raise TypeError(f"policy must be a deepig.Policy, got {type(policy).__name__}")
    old = check_int("old", old, 1, policy.hidden - 1)
    episodes = check_int("episodes", episodes, 1, 10_000)
    actor = policy.named_params()["actor_linear.weight"]
    config = policy.env_config()
    spread_old, spread_new, changed, steps = 0.0, 0.0, 0, 0
    for i in range(episodes):
        config.seed = check_seed("seed", seed + i)
        world = World(config)
        world.reset()
        state = policy.initial_state(config.num_robots)
        for _ in range(config.nt):
            obs = world.observations()
            h = policy.evaluate_outputs(obs, state)["h"]
            part_old, part_new = h[:, :old] @ actor[:, :old].T, h[:, old:] @ actor[:, old:].T
            spread_old += float(np.ptp(part_old, axis=1).sum())
            spread_new += float(np.ptp(part_new, axis=1).sum())
            changed += int((part_old.argmax(1) != (part_old + part_new).argmax(1)).sum())
            steps += h.shape[0]
            actions, state = policy.act(obs, state)
            world.step(np.asarray(actions).reshape(-1))
    return {
        "logit_spread_old": spread_old / steps,
        "logit_spread_new": spread_new / steps,
        "greedy_changed": changed / steps,
        "robot_steps": float(steps),
    }


def main() -> None:
    """Command line: a checkpoint, ``--hidden`` and/or ``--channels``, ``--seed``,
    ``--out``; or ``--use OLD``."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint", type=Path)
    ap.add_argument("--hidden", type=int, help="the new LSTM size")
    ap.add_argument("--channels", type=int, help="the new filters per convolution layer")
    ap.add_argument("--seed", type=int, default=0, help="draws the new units' weights")
    ap.add_argument("--out", type=Path)
    ap.add_argument(
        "--use",
        type=int,
        metavar="OLD",
        help="instead: report how much the units beyond the first OLD act on the policy",
    )
    args = ap.parse_args()
    if args.use is not None:
        try:
            use = new_unit_use(Policy.load(args.checkpoint), args.use)
        except (ValueError, TypeError) as e:
            ap.error(str(e))
        print(
            f"logit spread from the first {args.use} units {use['logit_spread_old']:.3f}, "
            f"from the others {use['logit_spread_new']:.3f}; greedy move changed by the "
            f"others in {100 * use['greedy_changed']:.1f}% of {use['robot_steps']:.0f} steps"
        )
        return
    if (args.hidden is None and args.channels is None) or args.out is None:
        ap.error("--out and --hidden or --channels are required (or --use OLD)")
    try:
        policy = Policy.load(args.checkpoint)
        wide = policy
        if args.hidden is not None:
            wide = widen(wide, args.hidden, args.seed)
        if args.channels is not None:
            wide = widen_channels(wide, args.channels, args.seed)
    except (ValueError, TypeError) as e:
        ap.error(str(e))
    wide.save(args.out)
    size = f"{wide.params.size:,} parameters"
    print(
        f"LSTM {policy.hidden} -> {wide.hidden} units, {policy.channels} -> {wide.channels} "
        f"filters ({size}) -> {args.out}"
    )


if __name__ == "__main__":
    main()

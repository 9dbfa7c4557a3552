"""Whether a larger network could match the posterior teacher better than the shipped
agent does (RESULTS.md, section 31): a supervised test of the network's capacity.

    python tools/capacity_study.py collect pretrained:boxes-n1 --episodes 3000 \
        --seed 19300000000 --samples 256 --out runs/s20/states.npz
    python tools/capacity_study.py fit runs/s20/states.npz --model paper --epochs 8 \
        --out runs/s20/paper.pt
    python tools/capacity_study.py evaluate runs/s20/paper.pt --episodes 1000 \
        --seed 19400000000

``collect`` runs the agent's own greedy episodes of one-robot boxes and records, at every
state before every cell is measured, the robot's observation, the agent's move and the
moves of two copies of the posterior planner with different seeds (``--samples`` fields
each). ``fit`` trains a feed-forward network (PyTorch) on the first copy's moves over
the first 80% of the episodes and reports, on the rest, how often its move is the second
copy's: the same measure as for the agent and for the planner against itself. The
observation shows every measured cell, its value up to the min-max scale of the values
measured so far (docs/semantics.md; RESULTS.md section 30 (v) found that scale worth
little to the planner), so a network without memory can nearly compute the planner's
move from it.
``evaluate`` runs fitted networks as greedy policies beside the shipped agent and the
meander on the same episodes.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any, Mapping, Optional

import deepig
import numpy as np
from compare_agents import greedy_states


def collect(agent: str, episodes: int, seed: int, samples: int, out: Path) -> None:
    """Records the agent's greedy states with two posterior planners' moves (module doc)."""
    config, visits = greedy_states(agent, episodes, seed)
    first = deepig.planners.make("posterior", seed=11, samples=samples).core(config)
    second = deepig.planners.make("posterior", seed=22, samples=samples).core(config)
    obs, agent_moves, t1, t2, episode, step = [], [], [], [], [], []
    start = time.time()
    current = -1
    for t, world, action in visits:
        if t == 0:
            current += 1
            if current % 200 == 0:
                print(f"  episode {current}/{episodes}, {len(obs)} states, "
                      f"{time.time() - start:.0f} s", flush=True)
        o = np.asarray(world.observations())[0, 0]
        obs.append(np.round(o * 255).astype(np.uint8))
        agent_moves.append(action)
        t1.append(int(np.asarray(first.act(world))[0]))
        t2.append(int(np.asarray(second.act(world))[0]))
        episode.append(current)
        step.append(t)
    a, b, c = (np.array(m, np.int8) for m in (agent_moves, t1, t2))
    np.savez_compressed(
        out, obs=np.stack(obs), agent=a, teacher1=b, teacher2=c,
        episode=np.array(episode, np.int32), step=np.array(step, np.int16),
        samples=samples, seed=seed, source=agent)
    print(f"{len(obs)} states from {episodes} episodes in {time.time() - start:.0f} s; "
          f"teacher self-agreement {np.mean(b == c):.3f}, agent = teacher2 {np.mean(a == c):.3f}")


#: (convolution filters, hidden units) of each network :func:`make_model` builds.
MODELS = {"paper": (32, 256), "widefc": (32, 512), "wideconv": (64, 256), "wide": (64, 512)}


def make_model(kind: str) -> Any:
    """The feed-forward networks of the study: ``paper`` is the shipped network's
    convolutions (4 x 32 filters, stride 2, 42 -> 3) and a 256-unit hidden layer in place
    of its LSTM; ``wide`` doubles the filters and the hidden layer, ``wideconv`` only the
    filters, ``widefc`` only the hidden layer."""
    from torch import nn

    channels, hidden = MODELS[kind]
    layers: list[Any] = []
    cin = 1
    for _ in range(4):
        layers += [nn.Conv2d(cin, channels, 3, stride=2, padding=1), nn.ELU()]
        cin = channels
    layers += [nn.Flatten(), nn.Linear(channels * 9, hidden), nn.ELU(), nn.Linear(hidden, 4)]
    return nn.Sequential(*layers)


def split(data: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Train and test masks: the first 80% of the episodes train."""
    episode = data["episode"]
    cut = int(0.8 * (episode.max() + 1))
    return episode < cut, episode >= cut


def fit(states: Path, kind: str, epochs: int, batch: int, lr: float, out: Path,
        seed: int) -> dict[str, Any]:
    """Trains ``kind`` on the first planner copy's moves; returns the test agreements
    (``train_teacher1`` on a random 50,000 of the training states)."""
    import torch

    torch.manual_seed(seed)
    torch.set_num_threads(2)
    data = np.load(states)
    train, test = split(data)
    x = torch.from_numpy(data["obs"]).unsqueeze(1)  # uint8, scaled per batch
    y1 = torch.from_numpy(data["teacher1"].astype(np.int64))
    y2 = data["teacher2"]
    agent = data["agent"]
    tr = np.flatnonzero(train)
    te = np.flatnonzero(test)
    if len(tr) < batch or len(te) == 0:
        raise ValueError(
            f"states: {len(tr)} training and {len(te)} test states; fit needs at least "
            f"batch={batch} training states and one test state (collect more episodes)"
        )
    model = make_model(kind).to(memory_format=torch.channels_last)  # faster on CPU
    opt = torch.optim.Adam(model.parameters(), lr=lr)
    steps = epochs * (len(tr) // batch)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=steps)
    rng = np.random.default_rng(seed)

    def predict(idx: np.ndarray) -> np.ndarray:
        """The model's greedy moves at the states ``idx``."""
        model.eval()
        moves = []
        with torch.no_grad():
            for i in range(0, len(idx), 4096):
                j = idx[i:i + 4096]
                moves.append(model(x[j].float() / 255).argmax(1).numpy())
        model.train()
        return np.concatenate(moves)

    history = []
    start = time.time()
    for epoch in range(epochs):
        order = rng.permutation(tr)
        total = 0.0
        for i in range(len(tr) // batch):
            j = order[i * batch:(i + 1) * batch]
            loss = torch.nn.functional.cross_entropy(model(x[j].float() / 255), y1[j])
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            total += float(loss.detach())
        pred = predict(te)
        row = {"epoch": epoch + 1, "train_loss": total / (len(tr) // batch),
               "test_teacher1": float(np.mean(pred == data["teacher1"][te])),
               "test_teacher2": float(np.mean(pred == y2[te])),
               "seconds": time.time() - start}
        history.append(row)
        print(json.dumps(row), flush=True)
    sample = np.sort(rng.choice(tr, size=min(50000, len(tr)), replace=False))
    train_pred = predict(sample)
    result = {
        "kind": kind, "epochs": epochs, "lr": lr, "batch": batch, "seed": seed,
        "train_states": int(len(tr)), "test_states": int(len(te)),
        "params": sum(p.numel() for p in model.parameters()),
        "train_teacher1": float(np.mean(train_pred == data["teacher1"][sample])),
        "test_teacher1": history[-1]["test_teacher1"],
        "test_teacher2": history[-1]["test_teacher2"],
        "agent_teacher2": float(np.mean(agent[te] == y2[te])),
        "teacher_self": float(np.mean(data["teacher1"][te] == y2[te])),
        "history": history,
    }
    torch.save(model.state_dict(), out)
    out.with_suffix(".json").write_text(json.dumps(result, indent=1))
    print(json.dumps({k: v for k, v in result.items() if k != "history"}))
    return result


class TorchAgent:
    """A fitted network as an agent of :func:`deepig.planners.run_episodes`: the move of
    the highest logit for each robot's observation (no memory)."""

    def __init__(self, model: Any) -> None:
        self.model = model.eval()

    def initial_state(self, *batch: int) -> None:
        """No recurrent state."""
        return None

    def act(self, observations: Any, state: Any, greedy: bool = True) -> tuple[Any, Any]:
        """Greedy moves, shape (B, N)."""
        import torch

        obs = np.asarray(observations, dtype=np.float32)
        b, n = obs.shape[:2]
        with torch.no_grad():
            logits = self.model(torch.from_numpy(obs.reshape(b * n, *obs.shape[2:])))
        return logits.argmax(1).numpy().reshape(b, n).astype(np.int32), None


def closed_loop(
    models: list[Path], episodes: int, seed: int, out: Optional[Path],
    incumbent: str = "pretrained:boxes-n1",
) -> dict[str, Any]:
    """The fitted networks as policies, with ``incumbent`` (the agent whose states they
    were fitted on) and the meander, on the same ``episodes`` episodes (seeds ``seed +
    i``): AUC, ratio to the meander, and the paired difference to the incumbent."""
    import torch
    from compare_agents import load, paired
    from deepig.datasets import task_fields

    torch.set_num_threads(2)
    shipped = load(incumbent)
    fields = {**task_fields("boxes"), **shipped.observation_fields(), "num_robots": 1}
    agents: dict[str, Any] = {"incumbent": shipped, "meander": deepig.planners.make("meander")}
    for path in models:
        kind = json.loads(path.with_suffix(".json").read_text())["kind"]
        model = make_model(kind)
        model.load_state_dict(torch.load(path))
        agents[path.stem] = TorchAgent(model)
    env = deepig.VecEnv(episodes, num_threads=2, **fields)
    auc = {name: deepig.planners.run_episodes(agent, env, seed=seed)["auc"]
           for name, agent in agents.items()}
    meander = float(np.mean(auc["meander"]))
    result: dict[str, Any] = {"episodes": episodes, "seed": seed}
    for name, a in auc.items():
        mean, half = paired(a, auc["incumbent"])
        result[name] = {"auc": float(np.mean(a)), "ratio": float(np.mean(a)) / meander,
                        "vs_shipped": [mean, half]}
        print(f"{name:12s} AUC {np.mean(a):6.2f}  / meander {np.mean(a) / meander:.3f}  "
              f"vs incumbent {mean:+.2f} +- {half:.2f}")
    if out is not None:
        out.write_text(json.dumps(result, indent=1))
    return result


def main(argv: Optional[list[str]] = None) -> None:
    """Command line: see the module doc."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("collect")
    c.add_argument("agent")
    c.add_argument("--episodes", type=int, default=2000)
    c.add_argument("--seed", type=int, default=19_300_000_000)
    c.add_argument("--samples", type=int, default=256)
    c.add_argument("--out", type=Path, required=True)
    f = sub.add_parser("fit")
    f.add_argument("states", type=Path)
    f.add_argument("--model", choices=list(MODELS), default="paper")
    f.add_argument("--epochs", type=int, default=8)
    f.add_argument("--batch", type=int, default=256)
    f.add_argument("--lr", type=float, default=1e-3)
    f.add_argument("--seed", type=int, default=0)
    f.add_argument("--out", type=Path, required=True)
    e = sub.add_parser("evaluate")
    e.add_argument("models", type=Path, nargs="+")
    e.add_argument("--episodes", type=int, default=1000)
    e.add_argument("--seed", type=int, default=19_400_000_000)
    e.add_argument("--json", type=Path)
    e.add_argument("--incumbent", default="pretrained:boxes-n1",
                   help="the agent the states came from (collect's agent)")
    args = ap.parse_args(argv)
    if args.cmd == "evaluate":
        closed_loop(args.models, args.episodes, args.seed, args.json, args.incumbent)
    elif args.cmd == "collect":
        collect(args.agent, args.episodes, args.seed, args.samples, args.out)
    else:
        fit(args.states, args.model, args.epochs, args.batch, args.lr, args.out, args.seed)


if __name__ == "__main__":
    main()

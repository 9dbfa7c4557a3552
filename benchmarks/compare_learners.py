"""Learners side by side: the C++ MR-A3C and SB3 PPO under one wall-clock budget.

Each learner trains alone on the machine (one after the other, each with both cores:
MR-A3C on ``--threads`` worker threads, SB3 with ``torch.set_num_threads(--threads)`` and
the C++ batch stepped on ``--threads`` threads) for ``--minutes`` of training wall time on
the same task. Every ``--eval-every`` seconds of training the clock is paused and the
current policy is evaluated greedily on the same held-out episodes: a
:class:`deepig.VecEnv` of ``--eval-episodes`` environments reset with seed 1000000007,
so environment i replays seed 1000000007 + i, exactly the episodes
``deepig.Policy.evaluate`` and the trainer's learning curve use (checked at the first
MR-A3C evaluation). Both learners go through the same loop,
``deepig.planners.run_episodes``. The score is the AUC (sum of NRMSE over the episode's
``nt`` steps; lower is better). The meander and random planners on the same seeds give
reference lines. The learners are interleaved chunk by chunk, so load from elsewhere on
the machine hits both alike; ``OMP_WAIT_POLICY=PASSIVE`` keeps PyTorch's threads from
spin-waiting while other threads hold the cores.

Writes ``<out>/compare_learners.csv`` and ``<out>/compare_learners.png`` and prints a table::

    python benchmarks/compare_learners.py --minutes 4 --out docs/results
"""

from __future__ import annotations

import os

# PyTorch's OpenMP threads spin-wait by default; on a machine whose cores are also busy
# (other users' jobs) that made one PPO iteration take 11 s instead of 0.9 s (measured
# here). It must be set before torch loads.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import argparse  # noqa: E402
import csv  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Any, Callable, Optional  # noqa: E402

import deepig  # noqa: E402
import numpy as np  # noqa: E402
from deepig.planners import run_episodes  # noqa: E402

EVAL_SEED = 1_000_000_007


class SB3Agent:
    """An SB3 model behind DeepIG's agent interface (``initial_state`` / ``act``).

    Observations (B, N, 1, H, W) float32 become the uint8 (B * N, 1, H, W) batch the
    model was trained on (:class:`deepig.adapters.sb3.SB3VecEnv`'s default format).
    """

    def __init__(self, model: Any) -> None:
        """Wraps a trained SB3 model (``PPO``, ...)."""
        self.model = model

    def initial_state(self, *batch: int) -> None:
        """Stateless (no recurrent policy)."""
        return None

    def act(self, observations: np.ndarray, state: Any, greedy: bool = True) -> tuple[Any, Any]:
        """``(actions (B, N), None)``; greedy is the most probable action."""
        b, n = observations.shape[:2]
        u8 = np.rint(observations.reshape(b * n, *observations.shape[2:]) * 255.0)
        actions, _ = self.model.predict(u8.astype(np.uint8), deterministic=greedy)
        return np.asarray(actions).reshape(b, n), None


def evaluate(agent: Any, env: deepig.VecEnv) -> dict[str, float]:
    """Greedy episodes on seeds EVAL_SEED + i: mean/std AUC and the collision rate."""
    r = run_episodes(agent, env, seed=EVAL_SEED, greedy=True)
    return {
        "mean_auc": float(r["auc"].mean()),
        "std_auc": float(r["auc"].std()),
        "collision_rate": float((r["collisions"] > 0).mean()),
    }


def _row(learner: str, wall: float, steps: int, ev: dict[str, float]) -> dict[str, Any]:
    return {"learner": learner, "wall_seconds": round(wall, 2), "agent_steps": int(steps), **ev}


def _print_row(row: dict[str, Any]) -> None:
    print(
        f"{row['learner']:>8} {row['wall_seconds']:8.1f} s {row['agent_steps']:>11,} "
        f"{row['mean_auc']:8.2f} ± {row['std_auc']:5.2f} {100 * row['collision_rate']:6.0f}%",
        flush=True,
    )


class A3CLearner:
    """The C++ MR-A3C (``deepig.Trainer``): one ``train()`` call per chunk.

    The trainer's own learning-curve evaluation is off (``eval_episodes=0``); each chunk
    is ended by the progress callback (the trainer calls it every 0.2 s), so the clock
    stops while we evaluate.
    """

    name = "MR-A3C"

    def __init__(self, args: argparse.Namespace, env_kw: dict[str, Any]) -> None:
        """Builds the trainer for ``args``' task."""
        self._deadline = 0.0
        self.trainer = deepig.Trainer(
            task=args.task,
            robots=args.robots,
            threads=args.threads,
            minutes=args.minutes,
            eval_episodes=0,
            eval_interval=1e9,
            seed=args.seed,
            preset="paper",  # Table I, the measured protocol
            progress=self._tick,
            **env_kw,
        )

    def _tick(self, progress: dict[str, Any]) -> bool:
        return time.monotonic() < self._deadline

    def train_for(self, seconds: float) -> None:
        """Trains for about ``seconds`` (0.2 s granularity)."""
        self._deadline = time.monotonic() + seconds
        self.trainer.train()

    @property
    def agent_steps(self) -> int:
        """Agent-steps trained so far."""
        return self.trainer.agent_steps

    def agent(self) -> Any:
        """The current network as a :class:`deepig.Policy`."""
        return self.trainer.policy()


def trainer_env(args: argparse.Namespace) -> dict[str, Any]:
    """The task as config fields (what ``Policy.evaluate`` takes)."""
    return {"generator": args.task, "num_robots": args.robots, **parse_config(args.config)}


class SB3Learner:
    """SB3 PPO (``CnnPolicy``) on :class:`deepig.adapters.sb3.SB3VecEnv`.

    A chunk is whole PPO iterations (``learn`` of one rollout each) until the chunk's
    time is used, so no collected step is thrown away; the last iteration may overrun
    the chunk by up to one iteration, and that time is counted.
    """

    name = "SB3 PPO"

    def __init__(self, args: argparse.Namespace, env_kw: dict[str, Any]) -> None:
        """Builds the env and the model (rl-zoo's Atari PPO settings, constant lr)."""
        from deepig.adapters.sb3 import DeepIGCNN, SB3VecEnv
        from stable_baselines3 import PPO

        self.env = SB3VecEnv(
            num_envs=args.sb3_envs,
            num_threads=args.threads,
            generator=args.task,
            num_robots=args.robots,
            **env_kw,
        )
        self.env.seed(args.seed)
        policy_kwargs: dict[str, Any] = {}
        if args.sb3_extractor == "deepig":
            policy_kwargs["features_extractor_class"] = DeepIGCNN
        self.model = PPO(
            "CnnPolicy",
            self.env,
            n_steps=args.sb3_n_steps,
            batch_size=256,
            n_epochs=4,
            learning_rate=2.5e-4,
            clip_range=0.1,
            ent_coef=0.01,
            vf_coef=0.5,
            gamma=args.sb3_gamma,
            policy_kwargs=policy_kwargs,
            seed=args.seed,
            device="cpu",
            verbose=0,
        )
        self._rollout = args.sb3_n_steps * self.env.num_envs
        self.iteration_seconds = 0.0
        self._iterations = 0
        self._agent = SB3Agent(self.model)

    def train_for(self, seconds: float) -> None:
        """Whole PPO iterations while the chunk has at least half an iteration left.

        (An iteration takes about ``self.iteration_seconds``, a running mean; so the
        chunk ends within half an iteration of ``seconds``, early or late.)
        """
        end = time.monotonic() + seconds
        while time.monotonic() + 0.5 * self.iteration_seconds < end:
            t0 = time.monotonic()
            self.model.learn(total_timesteps=self._rollout, reset_num_timesteps=False)
            dt = time.monotonic() - t0
            self._iterations += 1
            self.iteration_seconds += (dt - self.iteration_seconds) / self._iterations

    @property
    def agent_steps(self) -> int:
        """Agent-steps (SB3 timesteps: one per robot slot per step) trained so far."""
        return int(self.model.num_timesteps)

    def agent(self) -> Any:
        """The model behind the agent interface."""
        return self._agent


def run(learners: list[Any], args: argparse.Namespace, eval_env: deepig.VecEnv) -> list:
    """Interleaves the learners chunk by chunk (so background load hits them alike)."""
    rows = []
    walls = {ln.name: 0.0 for ln in learners}
    for ln in learners:
        rows.append(_row(ln.name, 0.0, 0, evaluate(ln.agent(), eval_env)))
        _print_row(rows[-1])
    budget = args.minutes * 60
    while any(walls[ln.name] < budget - 0.5 for ln in learners):
        for ln in learners:
            if walls[ln.name] >= budget - 0.5:
                continue
            t0 = time.monotonic()
            ln.train_for(min(args.eval_every, budget - walls[ln.name]))
            walls[ln.name] += time.monotonic() - t0
            ev = evaluate(ln.agent(), eval_env)  # the clock is paused
            rows.append(_row(ln.name, walls[ln.name], ln.agent_steps, ev))
            _print_row(rows[-1])
    return rows


def check_seeds(policy: deepig.Policy, args: argparse.Namespace, eval_env: deepig.VecEnv) -> float:
    """Our loop's AUC for ``policy`` equals ``Policy.evaluate``'s on its seeds (else raises)."""
    ours = evaluate(policy, eval_env)["mean_auc"]
    ref = policy.evaluate(episodes=args.eval_episodes, seed=EVAL_SEED, **trainer_env(args))
    if abs(ours - ref["mean_auc"]) > 1e-6:
        raise RuntimeError(
            "the evaluation loop disagrees with Policy.evaluate on the same seeds: "
            f"{ours} vs {ref['mean_auc']}"
        )
    return ours


def parse_config(items: list[str]) -> dict[str, Any]:
    """``KEY=VALUE`` config fields (ints and floats parsed, anything else a string)."""
    out: dict[str, Any] = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"--config takes KEY=VALUE items, got {item!r}")
        key, value = item.split("=", 1)
        for cast in (int, float):
            try:
                out[key] = cast(value)
                break
            except ValueError:
                continue
        else:
            out[key] = value
    return out


def main(argv: Optional[list[str]] = None) -> int:
    """Runs the comparison; returns the exit status."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=5.0, help="training budget per learner")
    ap.add_argument("--eval-every", type=float, default=30.0, help="seconds of training")
    ap.add_argument("--eval-episodes", type=int, default=50)
    ap.add_argument("--task", default="boxes")
    ap.add_argument("--robots", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2, help="cores each learner may use")
    ap.add_argument("--config", nargs="*", default=[], help="extra KEY=VALUE config fields")
    ap.add_argument("--learners", nargs="+", default=["a3c", "sb3"], choices=["a3c", "sb3"])
    ap.add_argument("--sb3-envs", type=int, default=8, help="environments in SB3's batch")
    ap.add_argument("--sb3-n-steps", type=int, default=128, help="PPO rollout length")
    ap.add_argument("--sb3-gamma", type=float, default=0.99)
    ap.add_argument("--sb3-extractor", choices=["nature", "deepig"], default="nature")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("results/compare_learners"))
    args = ap.parse_args(argv)
    for name in ("minutes", "eval_every"):
        if getattr(args, name) <= 0:
            ap.error(f"--{name.replace('_', '-')} must be > 0")
    for name in ("eval_episodes", "robots", "threads", "sb3_envs", "sb3_n_steps"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be >= 1")
    env_kw = parse_config(args.config)
    eval_env = deepig.VecEnv(
        num_envs=args.eval_episodes, num_threads=args.threads, **trainer_env(args)
    )
    load = os.getloadavg()
    print(
        f"task {args.task}, {args.robots} robot(s), {args.minutes:g} min per learner, "
        f"{args.threads} threads, eval every {args.eval_every:g} s on {args.eval_episodes} "
        f"seeds from {EVAL_SEED}; load average before: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}",
        flush=True,
    )
    refs = {}
    for name in ("meander", "random"):
        ev = evaluate(deepig.planners.make(name, seed=0), eval_env)
        refs[name] = ev["mean_auc"]
        print(f"{name:>8}: AUC {ev['mean_auc']:.2f} ± {ev['std_auc']:.2f}", flush=True)
    header = f"{'learner':>8} {'train time':>10} {'agent-steps':>11} {'AUC':>8}   {'std':>5}"
    print(f"{header} {'coll.':>6}")
    if "sb3" in args.learners:
        import torch

        torch.set_num_threads(args.threads)
    kinds: dict[str, Callable] = {"a3c": A3CLearner, "sb3": SB3Learner}
    learners = [kinds[k](args, env_kw) for k in args.learners]
    rows = run(learners, args, eval_env)
    for ln in learners:
        if isinstance(ln, A3CLearner):
            auc = check_seeds(ln.agent(), args, eval_env)
            print(f"check: Policy.evaluate on seeds {EVAL_SEED}+i gives the same AUC ({auc:.2f})")
    args.out.mkdir(parents=True, exist_ok=True)
    csv_path = args.out / "compare_learners.csv"
    with open(csv_path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    from deepig.plots import plot_auc_vs_time

    curves: dict[str, dict[str, list[float]]] = {}
    for r in rows:
        c = curves.setdefault(r["learner"], {"wall_seconds": [], "mean_auc": [], "std_auc": []})
        for k in c:
            c[k].append(r[k])
    png = plot_auc_vs_time(
        curves,
        args.out / "compare_learners.png",
        references=refs,
        title=f"{args.task}, N={args.robots}: {args.minutes:g} min each, "
        f"{args.eval_episodes} held-out seeds",
    )
    print("\nfinal (lower is better):")
    for name in curves:
        last = [r for r in rows if r["learner"] == name][-1]
        best = min(r["mean_auc"] for r in rows if r["learner"] == name)
        print(
            f"  {name}: AUC {last['mean_auc']:.2f} ± {last['std_auc']:.2f} after "
            f"{last['agent_steps']:,} agent-steps (best {best:.2f})"
        )
    print(f"wrote {csv_path} and {png}; load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Stable-Baselines3 PPO on DeepIG's C++ batch: one SB3 slot per robot, one shared policy.

    python examples/sb3_ppo.py --envs 8 --robots 2 --steps 20000

Trains ``PPO("CnnPolicy")`` on :class:`deepig.adapters.sb3.SB3VecEnv`, then evaluates the
greedy policy on held-out seeds (1000000007 + i, as ``deepig.Policy.evaluate``) next to
the meander baseline. AUC is the sum of NRMSE over the episode: lower is better.
"""

from __future__ import annotations

import argparse
import time
from typing import Optional

import deepig
import numpy as np
from deepig.planners import run_episodes


def main(argv: Optional[list[str]] = None) -> None:
    """Parses the arguments, trains, evaluates, optionally saves the model."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--task", default="boxes", help="field generator")
    ap.add_argument("--robots", type=int, default=1)
    ap.add_argument("--envs", type=int, default=8, help="environments in the C++ batch")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--steps", type=int, default=8192, help="agent-steps to train")
    ap.add_argument("--n-steps", type=int, default=128, help="PPO rollout length per slot")
    ap.add_argument("--eval-episodes", type=int, default=20)
    ap.add_argument("--extractor", choices=["nature", "deepig"], default="nature")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--save", default=None, help="where to save the model (.zip)")
    args = ap.parse_args(argv)
    for name in ("robots", "envs", "threads", "steps", "n_steps", "eval_episodes"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be >= 1")

    import torch
    from deepig.adapters.sb3 import DeepIGCNN, SB3VecEnv
    from stable_baselines3 import PPO

    torch.set_num_threads(args.threads)
    env = SB3VecEnv(
        num_envs=args.envs, num_threads=args.threads, generator=args.task, num_robots=args.robots
    )
    env.seed(args.seed)
    policy_kwargs = {"features_extractor_class": DeepIGCNN} if args.extractor == "deepig" else {}
    model = PPO(
        "CnnPolicy",
        env,
        n_steps=args.n_steps,
        batch_size=256,
        n_epochs=4,
        learning_rate=2.5e-4,
        clip_range=0.1,
        ent_coef=0.01,
        policy_kwargs=policy_kwargs,
        seed=args.seed,
        device="cpu",
        verbose=1,
    )
    t0 = time.monotonic()
    model.learn(total_timesteps=args.steps)
    print(f"trained {model.num_timesteps:,} agent-steps in {time.monotonic() - t0:.1f} s")

    class Agent:  # DeepIG's agent interface over the SB3 model
        def initial_state(self, *batch: int) -> None:
            return None

        def act(self, obs: np.ndarray, state: None, greedy: bool = True) -> tuple:
            b, n = obs.shape[:2]
            u8 = np.rint(obs.reshape(b * n, *obs.shape[2:]) * 255).astype(np.uint8)
            actions, _ = model.predict(u8, deterministic=greedy)
            return actions.reshape(b, n), None

    eval_env = deepig.VecEnv(
        num_envs=args.eval_episodes, generator=args.task, num_robots=args.robots
    )
    ppo = run_episodes(Agent(), eval_env, seed=1_000_000_007)["auc"]
    meander = run_episodes(deepig.planners.make("meander"), eval_env, seed=1_000_000_007)["auc"]
    print(f"greedy PPO AUC {ppo.mean():.1f} ± {ppo.std():.1f} | meander {meander.mean():.1f}")
    if args.save:
        model.save(args.save)
        print(f"saved {args.save}")


if __name__ == "__main__":
    main()

"""RLlib PPO on DeepIG's PettingZoo env: every robot shares one policy.

    python examples/rllib_ppo.py --robots 2 --iterations 3

Starts a local Ray instance (``--cpus``, no dashboard), builds the config from
:func:`deepig.adapters.rllib.ppo_config` (``ParallelPettingZooEnv`` over a channel-last
view of ``deepig.parallel_env``) and prints each iteration's mean episode return.
"""

from __future__ import annotations

import argparse
import time
from typing import Optional


def main(argv: Optional[list[str]] = None) -> None:
    """Parses the arguments and runs a few PPO iterations."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--task", default="boxes", help="field generator")
    ap.add_argument("--robots", type=int, default=2)
    ap.add_argument("--iterations", type=int, default=2)
    ap.add_argument("--batch", type=int, default=560, help="agent-steps per iteration")
    ap.add_argument("--minibatch", type=int, default=140)
    ap.add_argument("--fragment", type=int, default=140, help="rollout fragment length")
    ap.add_argument("--cpus", type=int, default=2, help="CPUs for the local Ray instance")
    args = ap.parse_args(argv)
    for name in ("robots", "iterations", "batch", "minibatch", "fragment", "cpus"):
        if getattr(args, name) < 1:
            ap.error(f"--{name} must be >= 1")

    import ray
    from deepig.adapters.rllib import SHARED_POLICY, ppo_config

    ray.init(num_cpus=args.cpus, include_dashboard=False, log_to_driver=False)
    try:
        algo = ppo_config(
            num_robots=args.robots,
            rollout_fragment_length=args.fragment,
            train_batch_size=args.batch,
            minibatch_size=args.minibatch,
            generator=args.task,
        ).build_algo()
        for i in range(args.iterations):
            t0 = time.monotonic()
            result = algo.train()
            runners = result["env_runners"]
            loss = result["learners"][SHARED_POLICY]["total_loss"]
            ret = runners.get("episode_return_mean", float("nan"))
            print(
                f"iteration {i + 1}: episode return {ret:.3f} (all robots), loss {loss:.4f}, "
                f"{time.monotonic() - t0:.1f} s"
            )
        algo.stop()
    finally:
        ray.shutdown()


if __name__ == "__main__":
    main()

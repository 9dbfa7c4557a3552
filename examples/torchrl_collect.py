"""TorchRL on DeepIG: ``PettingZooWrapper`` over ``deepig.parallel_env``, a collector.

    python examples/torchrl_collect.py --robots 3 --frames 560

Collects batches with random actions through ``torchrl.collectors.Collector`` and prints
the tensordict's layout (the robots form one group, ``"robot"``) and the AUC of the
episodes that ended in each batch.
"""

from __future__ import annotations

import argparse
from typing import Optional


def main(argv: Optional[list[str]] = None) -> None:
    """Parses the arguments and collects."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--task", default="boxes", help="field generator")
    ap.add_argument("--robots", type=int, default=2)
    ap.add_argument("--frames", type=int, default=280, help="steps per batch")
    ap.add_argument("--batches", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    for name in ("robots", "frames", "batches"):
        if getattr(args, name) < 1:
            ap.error(f"--{name} must be >= 1")

    from deepig.adapters.torchrl import GROUP, make_env
    from torchrl.collectors import Collector
    from torchrl.envs.utils import RandomPolicy

    def factory() -> object:
        return make_env(seed=args.seed, num_robots=args.robots, generator=args.task)

    collector = Collector(
        factory,
        RandomPolicy(factory().full_action_spec),
        frames_per_batch=args.frames,
        total_frames=args.frames * args.batches,
    )
    for i, batch in enumerate(collector):
        if i == 0:
            print(batch)
        done = batch["next", "done"].reshape(-1)
        auc = batch["next", GROUP, "info", "episode_auc"][done][:, 0]
        rewards = batch["next", GROUP, "reward"].sum(dim=0).flatten()
        print(
            f"batch {i + 1}: {batch.batch_size[0]} steps, {int(done.sum())} episodes ended "
            f"(AUC {', '.join(f'{a:.1f}' for a in auc.tolist()) or '-'}), "
            f"return per robot {', '.join(f'{r:.3f}' for r in rewards.tolist())}"
        )
    collector.shutdown()


if __name__ == "__main__":
    main()

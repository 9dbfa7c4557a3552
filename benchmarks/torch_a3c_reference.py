"""A straightforward PyTorch A3C of the same network and hyperparameters (the reference).

The classic pytorch-a3c recipe (ikostrikov): one process per core, OMP_NUM_THREADS=1,
a shared model and a shared Adam, batch-1 acting, 20-step rollouts with the A3C loss,
gradient clipping at 50, on the same DeepIG environment (``deepig.World``).
Used by ``trainer_throughput.py``; run alone: ``python benchmarks/torch_a3c_reference.py``.
"""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np


def _make_shared_adam(params: Any, lr: float) -> Any:
    import torch

    class SharedAdam(torch.optim.Adam):
        """torch.optim.Adam whose state lives in shared memory (pytorch-a3c's SharedAdam)."""

        def __init__(self, parameters: Any, lr: float) -> None:
            super().__init__(parameters, lr=lr, betas=(0.9, 0.999), eps=1e-8)
            for group in self.param_groups:
                for p in group["params"]:
                    state = self.state[p]
                    state["step"] = torch.zeros(())
                    state["exp_avg"] = torch.zeros_like(p.data)
                    state["exp_avg_sq"] = torch.zeros_like(p.data)

        def share_memory(self) -> None:
            for group in self.param_groups:
                for p in group["params"]:
                    for v in self.state[p].values():
                        v.share_memory_()

    return SharedAdam(params, lr)


def _worker(
    rank: int, shared: Any, optimizer: Any, seconds: float, warmup: float, config: dict, out: Any
) -> None:
    os.environ["OMP_NUM_THREADS"] = "1"
    import deepig
    import torch
    import torch.nn.functional as F
    from deepig.torch_compat import actor_critic_module

    torch.set_num_threads(1)
    world = deepig.World(deepig.make_config(**config))
    world.reset(seed=1000 + rank)
    model = actor_critic_module(config.get("obs_height", 42), config.get("obs_width", 42))
    n = world.num_robots
    hx = torch.zeros(n, 256)
    cx = torch.zeros(n, 256)
    gamma, lam, tmax = 0.7, 1.0, 20
    start = time.perf_counter()
    counted = 0
    while True:
        now = time.perf_counter()
        if now - start > warmup + seconds:
            break
        model.load_state_dict(shared.state_dict())
        hx, cx = hx.detach(), cx.detach()
        values, log_probs, rewards, entropies = [], [], [], []
        done = False
        for _ in range(tmax):
            obs = torch.from_numpy(world.observations())
            value, logit, (hx, cx) = model(obs, (hx, cx))
            prob = F.softmax(logit, -1)
            log_prob = F.log_softmax(logit, -1)
            entropies.append(-(log_prob * prob).sum(1))
            action = prob.multinomial(num_samples=1).detach()
            log_probs.append(log_prob.gather(1, action)[:, 0])
            world.step(action[:, 0].numpy())
            rewards.append(torch.from_numpy(np.clip(world.rewards, -1, 1)))
            values.append(value[:, 0])
            if now - start > warmup:
                counted += n
            if world.truncated:
                done = True
                break
        R = torch.zeros(n)
        if not done:
            value, _, _ = model(torch.from_numpy(world.observations()), (hx, cx))
            R = value[:, 0].detach()
        values.append(R)
        policy_loss = value_loss = 0
        gae = torch.zeros(n)
        for i in reversed(range(len(rewards))):
            R = gamma * R + rewards[i]
            advantage = R - values[i]
            value_loss = value_loss + 0.5 * advantage.pow(2)
            delta = rewards[i] + gamma * values[i + 1].detach() - values[i].detach()
            gae = gae * gamma * lam + delta
            policy_loss = policy_loss - log_probs[i] * gae - 0.01 * entropies[i]
        optimizer.zero_grad()
        # The local model's gradients too: optimizer.zero_grad() clears only the shared
        # model's, and without this every backward() would add to all earlier rollouts'.
        model.zero_grad()
        (policy_loss + 0.5 * value_loss).sum().backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 50)
        for p, sp in zip(model.parameters(), shared.parameters()):
            sp._grad = p.grad
        optimizer.step()
        if done:
            world.reset()
            hx = torch.zeros(n, 256)
            cx = torch.zeros(n, 256)
    out.put(counted)


def run(processes: int = 2, seconds: float = 10.0, warmup: float = 3.0, **config: Any) -> float:
    """Training agent-steps per second of the reference over ``seconds`` (after warm-up)."""
    import torch
    import torch.multiprocessing as mp
    from deepig.torch_compat import actor_critic_module

    torch.manual_seed(0)
    shared = actor_critic_module(config.get("obs_height", 42), config.get("obs_width", 42))
    shared.share_memory()
    optimizer = _make_shared_adam(shared.parameters(), 1e-4)
    optimizer.share_memory()
    ctx = mp.get_context("fork")
    queue = ctx.Queue()
    procs = [
        ctx.Process(target=_worker, args=(r, shared, optimizer, seconds, warmup, config, queue))
        for r in range(processes)
    ]
    for p in procs:
        p.start()
    total = sum(queue.get() for _ in procs)
    for p in procs:
        p.join()
    return total / seconds


if __name__ == "__main__":
    print(f"PyTorch A3C reference: {run():,.0f} training agent-steps/s")

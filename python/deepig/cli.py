"""The ``deepig`` command line:
``deepig train|tune|evaluate|reproduce|plot-curve|baselines|demo``.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
from pathlib import Path
from typing import Any, Optional, Sequence

import numpy as np

from deepig import planners, plots
from deepig.datasets import (
    BUILTIN_TASKS,
    TASKS,
    cut_fields,
    load_raster,
    register_task,
    task_fields,
)
from deepig.demo import run as run_demo
from deepig.distributed import DistributedTrainer
from deepig.evaluate import DEFAULT_SEED, evaluate
from deepig.experiments import EXPERIMENTS, reproduce
from deepig.planners import NAMES as PLANNER_NAMES
from deepig.policy import SHIELD_RULES
from deepig.train import (
    AVOIDANCE_RULES,
    EXTRA_OPTIONS,
    IMITATION_TEACHERS,
    LR_SCHEDULES,
    PRESETS,
    Trainer,
)
from deepig.tune import add_tune_parser, cli_tune


def trainer_kwargs(args: argparse.Namespace) -> dict:
    """The ``deepig train`` options shared by the local and the Ray trainer."""
    return dict(
        task=args.task,
        robots=args.robots,
        units=args.units,
        minutes=args.minutes,
        agent_steps=args.agent_steps,
        out=args.out,
        resume=args.resume,
        eval_interval=args.eval_interval,
        eval_episodes=args.eval_episodes,
        checkpoint_minutes=args.checkpoint_minutes,
        seed=args.seed,
        preset=args.preset,
    )


def add_dataset_arguments(p: argparse.ArgumentParser, fields: str, order: str) -> None:
    """``--dataset FILE`` and how it becomes a task (docs/datasets.md)."""
    g = p.add_argument_group("your own raster (docs/datasets.md)")
    g.add_argument(
        "--dataset",
        type=Path,
        default=None,
        help="a raster file (GeoTIFF, netCDF, .npy, .npz): the task's fields; the task is "
        "named after the file unless --task names it",
    )
    g.add_argument("--band", type=int, default=1, help="1-based band / 2-D layer")
    g.add_argument("--variable", default=None, help="netCDF variable (default: the only one)")
    g.add_argument("--dataset-block", type=int, default=1, help="raster cells per grid cell")
    g.add_argument(
        "--fields",
        choices=["windows", "cut"],
        default=fields,
        help="windows: a random window of the raster per episode; cut: the raster cut into "
        f"non-overlapping fields, nodata windows left out (default: {fields})",
    )
    g.add_argument(
        "--dataset-order",
        choices=["random", "sequential"],
        default=order,
        help=f"which field an episode takes (default: {order}; sequential: episode i, field i)",
    )


def register_dataset(args: argparse.Namespace) -> None:
    """Registers ``--dataset`` as a task and points ``args.task`` at it."""
    if args.dataset is None:
        if args.task is None:
            args.task = "boxes"
        if args.task not in TASKS:
            raise SystemExit(
                f"deepig: unknown task {args.task!r}; known tasks: {', '.join(TASKS)} "
                "(or give your own raster with --dataset FILE)"
            )
        return
    side = args.rows or 10
    raster = load_raster(args.dataset, band=args.band, variable=args.variable, nodata="nan")
    holes = int(np.isnan(raster).sum())
    if holes and args.fields == "windows":
        raise SystemExit(
            f"deepig: {args.dataset} has {holes} nodata cells; --fields windows needs a raster "
            "without any: use --fields cut (it leaves out the windows that touch them)"
        )
    if args.fields == "cut":
        fields = cut_fields(raster, side, side, args.dataset_block)
    else:
        fields = raster
    name = args.task if args.task not in (None, *BUILTIN_TASKS) else args.dataset.stem
    if name in BUILTIN_TASKS:  # a file called terrain.tif must not shadow the built-in task
        name = f"{name}-file"
    register_task(
        name,
        fields,
        block=args.dataset_block,
        order=args.dataset_order,
        source=str(args.dataset),
        overwrite=True,
        rows=side,
        cols=side,
    )
    n = fields.shape[0] if args.fields == "cut" else 1
    print(
        f"task {name!r}: {n} field(s) from {args.dataset} ({raster.shape[0]} x "
        f"{raster.shape[1]} cells, {args.fields}, {args.dataset_order} order)",
        flush=True,
    )
    args.task = name


def _train(args: argparse.Namespace) -> int:
    register_dataset(args)

    options = {}
    for name in (
        "lr",
        "gamma",
        "gae_lambda",
        "entropy_coef",
        "value_coef",
        "max_grad_norm",
        "tmax",
        "reward_scale",
        *EXTRA_OPTIONS,  # each has its flag (--epochs ... --avoidance-rule, --hidden, --channels)
    ):
        value = getattr(args, name)
        if value is not None:
            options[name] = value
    if "shield_rule" in options:  # a rule implies the shield, as for deepig evaluate
        options.setdefault("shield", True)
    if args.reward_mode:
        options["reward_mode"] = args.reward_mode
    if args.estimator:
        options["estimator"] = args.estimator
    if args.render:
        options["render"] = args.render
    if args.view:
        options["view"] = args.view
    if args.others:
        options["others"] = args.others
    if args.auc_weighted_reward is not None:
        options["auc_weighted_reward"] = args.auc_weighted_reward
    if args.collision_penalty is not None:
        options["collision_penalty"] = args.collision_penalty
    if args.noise_std is not None:
        options["noise_std"] = args.noise_std
    if args.rows:
        options["rows"] = options["cols"] = args.rows
    if args.ray is not None:  # distributed MR-A3C (docs/distributed.md)
        if args.tensorboard is not None:
            print("--tensorboard is not supported with --ray (yet)", file=sys.stderr)
            return 2

        return _train_ray(args, options)
    trainer = Trainer(
        threads=args.threads, tensorboard=args.tensorboard, **trainer_kwargs(args), **options
    )
    return _run_trainer(trainer, args.out)


def _train_ray(args: argparse.Namespace, options: dict[str, Any]) -> int:
    """``deepig train --ray ADDRESS --workers W ...`` (``--ray local``: a local instance)."""
    address = None if args.ray == "local" else args.ray
    trainer = DistributedTrainer(
        address=address, workers=args.workers, **trainer_kwargs(args), **options
    )
    return _run_trainer(trainer, args.out)


def _interrupt(signum: int, frame: Any) -> None:
    """SIGTERM (and SIGINT) as Ctrl-C: the trainer saves a checkpoint and stops."""
    raise KeyboardInterrupt


def _run_trainer(trainer: Any, out: Path) -> int:
    """Trains, and says what was done (130 after Ctrl-C or SIGTERM, which save a
    checkpoint first). SIGINT is handled too: a job started in the background by a
    non-interactive shell (``deepig train ... &``) begins with it ignored."""
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, _interrupt)
    try:
        trainer.train()
    except KeyboardInterrupt:
        print(f"interrupted: saved {trainer.checkpoint_path}", file=sys.stderr)
        return 130
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    last = trainer.rows[-1]
    if isinstance(trainer, DistributedTrainer):
        by_worker = ", ".join(
            f"{k}: {v:,}" for k, v in sorted(trainer.stats["updates_by_worker"].items())
        )
        counts = (
            f"{trainer.agent_steps_done:,} agent-steps, {trainer.updates:,} updates "
            f"(by worker {by_worker})"
        )
    else:
        counts = f"{trainer.agent_steps:,} agent-steps, {trainer.updates:,} updates"
    print(
        f"done: {counts}; held-out AUC {last['mean_auc']:.2f} ± {last['std_auc']:.2f}; "
        f"wrote {out}/checkpoint.ckpt, learning_curve.csv, learning_curve.png"
    )
    return 0


def _plot_curve(args: argparse.Namespace) -> int:
    meta = json.loads((args.run / "config.json").read_text())
    env = {k: v for k, v in meta["env"].items() if k != "seed"}
    episodes = int(meta["trainer"]["eval_episodes"])
    seeds = [1_000_000_007 + i for i in range(episodes)]  # the trainer's held-out seeds
    references = {}
    for name in args.reference:
        result = planners.make(name, seed=0).evaluate(seeds, **env)
        references[f"{name} (same seeds)"] = float(result["auc"].mean())
        print(f"{name}: mean AUC {references[f'{name} (same seeds)']:.2f} on {episodes} seeds")
    out = plots.plot_learning_curves(
        {f"DeepIG (MR-A3C), N={meta['robots']}": args.run / "learning_curve.csv"},
        args.out or args.run / "learning_curve.png",
        references=references,
        title=f"MR-A3C on {meta['task']}, {meta['robots']} robot(s)",
    )
    print(f"wrote {out}")
    return 0


def _baselines(args: argparse.Namespace) -> int:
    seeds = list(range(args.seed, args.seed + args.episodes))
    print(f"| planner | {' | '.join(args.task)} |")
    print("|---|" + "---:|" * len(args.task))
    for name in args.planners:
        cells = []
        for task in args.task:
            if name in planners.BOXES_ONLY and task != "boxes":
                cells.append("n/a (boxes only)")
                continue
            r = planners.make(name, seed=0).evaluate(seeds, generator=task, num_robots=args.robots)
            auc = np.asarray(r["auc"])
            cells.append(f"{auc.mean():.1f} +- {auc.std():.1f}")
        print(f"| {name} | {' | '.join(cells)} |", flush=True)
    return 0


def _evaluate(args: argparse.Namespace) -> int:
    register_dataset(args)
    if args.episodes is None:  # a cut dataset: every field once; else the paper's 1000
        fields = task_fields(args.task).get("dataset")
        cut = args.dataset is not None and args.fields == "cut"
        args.episodes = len(fields) if cut and fields is not None else 1000
    config: dict = {}
    if args.estimator:
        config["estimator"] = args.estimator
    if args.noise_std is not None:
        config["noise_std"] = args.noise_std
    if args.rows:
        config["rows"] = config["cols"] = args.rows
    seeds = "" if args.seed is None else f" (seeds {args.seed}..{args.seed + args.episodes - 1})"
    print(
        f"evaluating {len(args.methods)} method(s) on {args.episodes} episodes of "
        f"{args.task}, N={args.robots}{seeds}",
        flush=True,
    )
    ev = evaluate(
        args.methods,
        task=args.task,
        robots=args.robots,
        episodes=args.episodes,
        seed=args.seed,
        entropy=True if args.entropy else None,
        greedy=not args.sample,
        num_threads=args.threads,
        progress=True,
        shield=True if args.shield else None,
        shield_rule=args.shield_rule,
        **config,
    )
    print(ev.table(args.reference))
    if args.out is not None:
        path = ev.save(args.out / "evaluation.json")
        figs = [plots.plot_nrmse(ev, args.out / "nrmse.png")]
        figs.append(plots.plot_auc_bars(ev, args.out / "auc.png"))
        if any(m.entropy is not None for m in ev):
            figs.append(plots.plot_entropy(ev, args.out / "entropy.png"))
        (args.out / "table.md").write_text(ev.table(args.reference) + "\n")
        print(
            f"wrote {path} (+ _summary.csv, _curves.csv), table.md, "
            + ", ".join(f.name for f in figs)
        )
    return 0


def _reproduce(args: argparse.Namespace) -> int:
    text = reproduce(
        args.out, only=args.only, episodes=args.episodes, seed=args.seed, num_threads=args.threads
    )
    print(text)
    print(f"wrote {args.out}/RESULTS.md and the figures beside it")
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Entry point of the ``deepig`` command."""
    p = argparse.ArgumentParser(prog="deepig", description="DeepIG command line")
    sub = p.add_subparsers(dest="command", required=True)
    t = sub.add_parser("train", help="train an MR-A3C agent")
    t.add_argument("--task", default=None, help=f"{', '.join(TASKS)} (default boxes)")
    t.add_argument("--robots", type=int, default=1)
    t.add_argument("--minutes", type=float, default=None)
    t.add_argument("--agent-steps", type=int, default=None)
    t.add_argument("--out", type=Path, required=True)
    t.add_argument("--resume", type=Path, default=None)
    t.add_argument("--threads", type=int, default=2)
    t.add_argument(
        "--preset",
        choices=list(PRESETS),
        default=None,
        help="tuned: the learning study's best from the reward alone (default; with "
        "--resume: the checkpoint's); teacher: tuned with the oracle as a teacher "
        "(--imitation-coef 1); paper: exactly Table I (docs/training.md)",
    )
    t.add_argument(
        "--units", type=int, default=8, help="basic units per thread (8: the study's, the agents')"
    )
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--eval-interval", type=float, default=10.0)
    t.add_argument("--eval-episodes", type=int, default=20)
    t.add_argument("--checkpoint-minutes", type=float, default=5.0)
    t.add_argument("--rows", type=int, default=None, help="grid side (rows = cols)")
    t.add_argument("--reward-mode", choices=["individual", "team"], default=None)
    t.add_argument(
        "--estimator",
        choices=["mean", "gp"],
        default=None,
        help="mean: DeepIG; gp: MB-DeepIG (GP hyperparameters fitted first)",
    )
    t.add_argument("--render", choices=["measurements", "estimate"], default=None)
    t.add_argument("--noise-std", type=float, default=None)
    t.add_argument(
        "--view",
        choices=["global", "egocentric"],
        default=None,
        help="global: the paper's picture; egocentric: centred on the robot (docs/semantics.md)",
    )
    t.add_argument(
        "--others",
        choices=["alike", "ranked"],
        default=None,
        help="alike: every other robot the same bar (the paper); ranked: a robot with a "
        "higher index drawn at the right of its cell (docs/semantics.md)",
    )
    t.add_argument(
        "--auc-weighted-reward",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="weight step t's reward by (nt - t + 1) / nt, as the AUC counts it "
        "(docs/semantics.md; default off, or the checkpoint's with --resume)",
    )
    t.add_argument(
        "--collision-penalty",
        type=float,
        default=None,
        help="a colliding robot's reward is -this (docs/semantics.md; default 1, the paper's, "
        "or the checkpoint's with --resume)",
    )
    t.add_argument(
        "--tensorboard", type=Path, default=None, help="write TensorBoard logs to this directory"
    )
    for name in (
        "lr",
        "gamma",
        "gae-lambda",
        "entropy-coef",
        "value-coef",
        "max-grad-norm",
        "reward-scale",
    ):
        t.add_argument(f"--{name}", type=float, default=None)
    t.add_argument(
        "--lr-schedule",
        choices=LR_SCHEDULES,
        default=None,
        help="the learning rate over this run's budget: constant (default, Table I), or from "
        '--lr down to --lr-final along a line or a half cosine (docs/training.md, "MR-A3C"); '
        "a resumed run keeps it only when named again, and then starts it again from --lr",
    )
    t.add_argument(
        "--lr-final",
        type=float,
        default=None,
        metavar="LR",
        help="where a linear or cosine --lr-schedule ends, in [0, --lr] (default 0)",
    )
    t.add_argument("--tmax", type=int, default=None)
    t.add_argument(
        "--epochs", type=int, default=None, help="epochs per rollout (1: A3C; >1: PPO-style)"
    )
    t.add_argument("--clip-ratio", type=float, default=None, help="PPO ratio clip (epochs > 1)")
    t.add_argument(
        "--normalize-advantage", action="store_true", default=None, help="per-rollout advantages"
    )
    t.add_argument(
        "--shield",
        action="store_true",
        default=None,
        help="train (and evaluate the curve) through the rank-order collision shield "
        "(docs/semantics.md); the agent then acts with it by default",
    )
    t.add_argument(
        "--shield-penalty",
        type=float,
        default=None,
        metavar="C",
        help="with --shield: a robot whose sampled move the shield replaced is paid -C for "
        "that step, so the network learns to avoid what the shield would stop (docs/training.md)",
    )
    t.add_argument(
        "--shield-rule",
        choices=SHIELD_RULES,
        default=None,
        help="the shield's rule in training and in the curve's evaluations (implies --shield; "
        "default intent; positions: the decentralised rule, docs/semantics.md); the agent "
        "then acts with it",
    )
    t.add_argument(
        "--avoidance-coef",
        type=float,
        default=None,
        metavar="C",
        help="learned collision avoidance: add C x -log P(safe move) to each robot's loss "
        "(which moves are safe: --avoidance-rule); the network then acts alone, with no "
        "shield (docs/training.md)",
    )
    t.add_argument(
        "--avoidance-rule",
        choices=AVOIDANCE_RULES,
        default=None,
        help="which moves --avoidance-coef counts safe: reachable (default: no other robot "
        "can reach the cell this step) or moves (no other robot moves to it this step); "
        "without --avoidance-coef it only sets what the unsafe_mass statistic counts",
    )
    t.add_argument(
        "--imitation-coef",
        type=float,
        default=None,
        metavar="C",
        help="teacher-guided training: add C x -log pi(teacher's move) to each robot's loss, "
        "the teacher (--imitation-teacher) acting on the same state; it acts only in "
        'training (docs/training.md, "Learning from a teacher")',
    )
    t.add_argument(
        "--teacher-value-coef",
        type=float,
        default=None,
        metavar="C",
        help="teacher-guided training from the teacher's move values (oracle or posterior): "
        "add C x the policy's expected regret under the teacher's lookahead value of each "
        "move to each robot's "
        'loss (docs/training.md, "Learning from a teacher")',
    )
    t.add_argument(
        "--imitation-teacher",
        choices=IMITATION_TEACHERS,
        default=None,
        help="the planner --imitation-coef imitates (default oracle, which reads the true field; "
        "posterior sees only the measurements, boxes only)",
    )
    t.add_argument(
        "--teacher-samples",
        type=int,
        default=None,
        metavar="K",
        help="fields the posterior teacher draws per decision (default 64, in [1, 4096]): "
        "more give less noisy labels at a growing cost in teacher time (BENCHMARKS.md)",
    )
    t.add_argument(
        "--hidden",
        type=int,
        default=None,
        metavar="H",
        help="LSTM size (default 256, the paper's); a resumed run takes its checkpoint's "
        '(tools/widen_network.py widens one; docs/training.md, "Network size")',
    )
    t.add_argument(
        "--channels",
        type=int,
        default=None,
        metavar="F",
        help="filters of each convolution layer (default 32, the paper's; in [1, 256]); a "
        "resumed run takes its checkpoint's (tools/widen_network.py --channels widens one)",
    )
    t.add_argument(
        "--ray",
        metavar="ADDRESS",
        default=None,
        help="train on a Ray cluster: auto, ray://HOST:10001, or local (docs/distributed.md)",
    )
    t.add_argument("--workers", type=int, default=2, help="Ray worker actors (with --ray)")
    add_dataset_arguments(t, fields="windows", order="random")
    c = sub.add_parser("plot-curve", help="plot a run's learning curve with baseline lines")
    c.add_argument("run", type=Path, help="a training output directory")
    c.add_argument("--reference", nargs="*", default=["meander"])
    c.add_argument("--out", type=Path, default=None)
    b = sub.add_parser("baselines", help="AUC table of the baseline planners (Markdown)")
    b.add_argument("--task", nargs="+", default=["boxes", "gaussian"])
    b.add_argument("--planners", nargs="+", default=list(PLANNER_NAMES))
    b.add_argument("--episodes", type=int, default=1000)
    b.add_argument("--robots", type=int, default=1)
    b.add_argument("--seed", type=int, default=1_000_000_007)

    e = sub.add_parser("evaluate", help="Monte Carlo comparison of policies and planners")
    e.add_argument(
        "--methods",
        nargs="+",
        default=["random", "smart_random", "meander"],
        help="planner names, checkpoint paths, or pretrained:NAME",
    )
    e.add_argument("--task", default=None, help=f"{', '.join(TASKS)} (default boxes)")
    e.add_argument("--robots", type=int, default=1)
    e.add_argument(
        "--episodes",
        type=int,
        default=None,
        help="default 1000; with a cut --dataset, one episode per field",
    )
    e.add_argument(
        "--seed",
        type=int,
        default=None,
        help=f"first episode's seed (default {DEFAULT_SEED}; 0 with a sequential dataset)",
    )
    e.add_argument("--estimator", choices=["mean", "gp"], default=None)
    e.add_argument("--noise-std", type=float, default=None)
    e.add_argument("--rows", type=int, default=None, help="grid side (rows = cols)")
    e.add_argument("--entropy", action="store_true", help="record the GP posterior entropy")
    e.add_argument("--sample", action="store_true", help="sample policy actions (not greedy)")
    e.add_argument(
        "--shield",
        action="store_true",
        help="pass every policy's actions through the rank-order collision shield "
        "(docs/semantics.md; or name one method NAME+shield)",
    )
    e.add_argument(
        "--shield-rule",
        choices=list(SHIELD_RULES),
        default=None,
        help="the shield's rule for every policy (implies --shield): intent (a robot "
        "claims the cell it moves to) or positions (every cell it can reach; decentralised)",
    )
    e.add_argument("--threads", type=int, default=None)
    e.add_argument("--reference", default="meander", help="the table's ratio column")
    e.add_argument("--out", type=Path, default=None)
    add_dataset_arguments(e, fields="cut", order="sequential")
    r = sub.add_parser("reproduce", help="the paper's experiments from the shipped agents")
    r.add_argument("--only", nargs="+", choices=list(EXPERIMENTS), default=None)
    r.add_argument("--episodes", type=int, default=1000)
    r.add_argument("--seed", type=int, default=DEFAULT_SEED)
    r.add_argument("--threads", type=int, default=None)
    r.add_argument("--out", type=Path, default=Path("results/paper"))
    d = sub.add_parser("demo", help="the headline comparison with the shipped agents")
    d.add_argument("--out", type=Path, default=Path("results/demo"))
    d.add_argument("--episodes", type=int, default=200)

    add_tune_parser(sub)
    args = p.parse_args(argv)
    if args.command == "tune":
        return cli_tune(args)
    if args.command == "train":
        if args.minutes is None and args.agent_steps is None:
            p.error("train needs --minutes and/or --agent-steps")
        return _train(args)
    if args.command == "plot-curve":
        return _plot_curve(args)
    if args.command == "baselines":
        return _baselines(args)
    if args.command == "evaluate":
        return _evaluate(args)
    if args.command == "reproduce":
        return _reproduce(args)

    run_demo(args.out, episodes=args.episodes)
    return 0


if __name__ == "__main__":
    sys.exit(main())

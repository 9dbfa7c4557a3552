"""Time to quality: how long MR-A3C takes, from scratch, to beat the meander.

For boxes with one robot, each preset (``tuned`` and ``paper``, docs/training.md) trains
from a fresh network on this machine, one after the other, with the held-out greedy AUC
measured on 200 episodes (the trainer's evaluation seeds 1,000,000,007 + i) every
``--eval-interval`` seconds. The meander is run on the same 200 episodes. The table gives,
per preset, the wall time and agent-steps at which the held-out AUC first reaches the
meander's, and first reaches 0.78 of it (the paper's DeepIG / meander on boxes), or
"not reached" with the best AUC seen within the cap. A preset's run stops once it reaches
0.78 of the meander or its ``--minutes`` cap. Wall time includes the evaluations.

    python benchmarks/time_to_quality.py [--minutes 60] [--presets tuned paper] \
        [--out runs/time_to_quality]

``--presets tuned teacher`` compares the reward-only preset with the one that has the
oracle as a teacher (docs/training.md, "Presets"). A variant beside the presets is
``LABEL=PRESET,OPTION=VALUE,...``, e.g. ``--presets "teacher-lr3e-4=teacher,lr=3e-4"``.

The CPU matters (AVX-512 Xeons have about twice the FLOPs of AVX2 EPYCs): the script
prints it with the results.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any, Optional

sys.path.insert(0, str(Path(__file__).resolve().parent))

from cpu import cpu_name  # noqa: E402

EVAL_SEED = 1_000_000_007


def meander_auc(episodes: int) -> float:
    """The meander's mean AUC on the trainer's held-out seeds."""
    import deepig
    from deepig.planners import make, run_episodes

    vec = deepig.VecEnv(num_envs=episodes, num_threads=2, num_robots=1)
    return float(run_episodes(make("meander"), vec, seed=EVAL_SEED)["auc"].mean())


def first_reaching(rows: list[dict[str, Any]], target: float) -> Optional[dict[str, Any]]:
    """The first curve row whose held-out AUC is at or below ``target``."""
    for r in rows:
        if r["mean_auc"] <= target:
            return r
    return None


def parse_variant(spec: str) -> tuple[str, str, dict[str, Any]]:
    """``PRESET`` or ``LABEL=PRESET,OPTION=VALUE,...`` as (label, preset, options); values
    are read as int, then float, else kept as text."""
    if "=" not in spec.split(",", 1)[0]:
        return spec, spec, {}
    label, rest = spec.split("=", 1)
    preset, *pairs = rest.split(",")
    options: dict[str, Any] = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep:
            raise SystemExit(f"--presets {spec!r}: {pair!r} is not OPTION=VALUE")
        value: Any = text
        for kind in (int, float):
            try:
                value = kind(text)
                break
            except ValueError:
                pass
        options[key] = value
    return label, preset, options


def run_preset(
    preset: str,
    minutes: float,
    target: float,
    eval_interval: float,
    episodes: int,
    out: Path,
    label: Optional[str] = None,
    options: Optional[dict[str, Any]] = None,
) -> list[dict[str, Any]]:
    """Trains one preset (with ``options`` on top) from scratch until ``target`` or the
    cap; returns the curve rows."""
    import deepig
    from deepig.train import ProgressPrinter

    printer = ProgressPrinter(every=30.0)

    def progress(p: dict[str, Any]) -> bool:
        printer(p)
        ev = p["last_eval"]
        return not (ev["env_steps"] > 0 and ev["mean_auc"] <= target)

    trainer = deepig.Trainer(
        task="boxes",
        robots=1,
        threads=2,
        units=8,
        minutes=minutes,
        eval_interval=eval_interval,
        eval_episodes=episodes,
        checkpoint_minutes=5.0,
        out=out / (label or preset),
        preset=preset,
        progress=progress,
        **(options or {}),
    )
    trainer.train()
    return trainer.rows


def main() -> int:
    """Runs the presets and prints the table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--minutes", type=float, default=60.0, help="cap per preset")
    ap.add_argument("--presets", nargs="+", default=["tuned", "paper"])
    ap.add_argument("--eval-interval", type=float, default=60.0)
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--out", type=Path, default=Path("runs/time_to_quality"))
    args = ap.parse_args()

    meander = meander_auc(args.episodes)
    paper_target = 0.78 * meander
    print(f"CPU: {cpu_name()}; meander AUC on {args.episodes} held-out episodes: {meander:.2f}")
    results = []
    for spec in args.presets:
        label, preset, options = parse_variant(spec)
        t0 = time.time()
        rows = run_preset(
            preset,
            args.minutes,
            paper_target,
            args.eval_interval,
            args.episodes,
            args.out,
            label=label,
            options=options,
        )
        best = min(rows[1:] or rows, key=lambda r: r["mean_auc"])
        entry = {
            "preset": label,
            "options": {"preset": preset, **options},
            "wall_minutes": (time.time() - t0) / 60,
            "agent_steps": rows[-1]["env_steps"],
            "best_auc": best["mean_auc"],
            "best_at_minutes": best["wall_seconds"] / 60,
        }
        for key, target in (("meander", meander), ("paper", paper_target)):
            hit = first_reaching(rows[1:], target)
            entry[f"{key}_minutes"] = hit["wall_seconds"] / 60 if hit else None
            entry[f"{key}_agent_steps"] = hit["env_steps"] if hit else None
        results.append(entry)
        print(json.dumps(entry), flush=True)
    (args.out / "time_to_quality.json").write_text(
        json.dumps({"cpu": cpu_name(), "meander": meander, "results": results}, indent=2)
    )

    def cell(minutes: Optional[float], steps: Optional[int]) -> str:
        if minutes is None:
            return f"not reached in {args.minutes:g} min"
        return f"{minutes:.1f} min, {steps / 1e6:.2f}M agent-steps"

    print()
    print(
        f"CPU: {cpu_name()}, 2 worker threads x 8 units; meander {meander:.2f}, "
        f"0.78 x meander {paper_target:.2f} ({args.episodes} held-out episodes)"
    )
    print()
    print("| preset | to the meander's AUC | to 0.78 of the meander's | best AUC (at) |")
    print("|---|---|---|---|")
    for e in results:
        print(
            f"| {e['preset']} | {cell(e['meander_minutes'], e['meander_agent_steps'])} | "
            f"{cell(e['paper_minutes'], e['paper_agent_steps'])} | "
            f"{e['best_auc']:.1f} ({e['best_at_minutes']:.1f} min) |"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

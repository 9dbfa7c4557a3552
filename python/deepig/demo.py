"""The main job (``make demo``): the headline comparison with the shipped agents.

One robot on boxes and on Gaussian fields: the shipped DeepIG agents against random,
smart random, meander and the oracle, every method on the same ``--episodes`` seeded
episodes (paper Sec. V-B). Writes the table (``RESULTS.md``), the NRMSE figures, the
JSON/CSV results, a picture and animation of one DeepIG episode and a picture of one
four-robot episode (with the decentralised collision shield) into ``--out``, and prints
the table.

    python -m deepig.demo --out results/demo --episodes 200
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Optional, Sequence

from deepig import plots
from deepig.evaluate import DEFAULT_SEED
from deepig.experiments import headline
from deepig.shipped import agent_name, available


def run(out: Path, episodes: int = 200, seed: Optional[int] = None) -> str:
    """Runs the headline comparison into ``out``; returns the Markdown it wrote."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    text = headline(out, episodes=episodes, seed=DEFAULT_SEED if seed is None else seed)
    agent = agent_name("boxes", 1)
    method = f"pretrained:{agent}" if agent in available() else "meander"
    pic = plots.plot_episode(
        method, out / "episode.png", seed=0, task="boxes", animation=out / "episode.gif"
    )
    text += f"\n### One episode ({method}, boxes, seed 0)\n\n![episode]({pic.name})\n"
    team = agent_name("boxes", 4)
    if team in available():
        # Four robots, each avoiding the others with its own network (learned avoidance,
        # docs/training.md), no shield.
        method4 = f"pretrained:{team}"
        pic4 = plots.plot_episode(method4, out / "episode_n4.png", seed=0, task="boxes", robots=4)
        text += f"\n### Four robots ({method4}, boxes, seed 0)\n\n![episode]({pic4.name})\n"
    (out / "RESULTS.md").write_text(text)
    print(text)
    print(
        f"wrote {out}/RESULTS.md, figures, JSON/CSV and episode.gif "
        f"in {time.perf_counter() - start:.0f} s"
    )
    return text


def main(argv: Optional[Sequence[str]] = None) -> None:
    """Command-line entry point."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--out", type=Path, default=Path("results/demo"))
    p.add_argument("--episodes", type=int, default=200)
    p.add_argument("--seed", type=int, default=None)
    args = p.parse_args(argv)
    run(args.out, episodes=args.episodes, seed=args.seed)


if __name__ == "__main__":
    main()

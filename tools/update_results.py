"""Regenerates the paper-experiment section of RESULTS.md from the shipped agents.

    python tools/update_results.py [--episodes 1000]

Runs ``deepig reproduce`` into results/paper/ (every array, gitignored), copies its
figures and summary CSVs into docs/results/paper/, and replaces the text between the
``<!-- reproduce:begin -->`` and ``<!-- reproduce:end -->`` markers of RESULTS.md.
"""

from __future__ import annotations

import argparse
import re
import shutil
import time
from pathlib import Path

from deepig.experiments import reproduce

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- reproduce:begin -->", "<!-- reproduce:end -->"


def main() -> None:
    """Command-line entry point."""
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--episodes", type=int, default=1000)
    p.add_argument("--out", type=Path, default=ROOT / "results" / "paper")
    args = p.parse_args()
    start = time.perf_counter()
    text = reproduce(args.out, episodes=args.episodes)
    docs = ROOT / "docs" / "results" / "paper"
    docs.mkdir(parents=True, exist_ok=True)
    for f in sorted(args.out.glob("*.png")) + sorted(args.out.glob("*_summary.csv")):
        shutil.copyfile(f, docs / f.name)
    text = re.sub(r"\]\(([^)/]+\.png)\)", r"](docs/results/paper/\1)", text)
    minutes = (time.perf_counter() - start) / 60
    section = (
        f"{BEGIN}\n_Regenerate: `python tools/update_results.py --episodes {args.episodes}` "
        f"(`deepig reproduce --episodes {args.episodes}`; {minutes:.0f} min on this machine). "
        f"Summary CSVs beside the figures in docs/results/paper/._\n\n{text}\n{END}"
    )
    results = ROOT / "RESULTS.md"
    body = results.read_text()
    if BEGIN in body:
        body = re.sub(
            re.escape(BEGIN) + ".*?" + re.escape(END), lambda _: section, body, flags=re.S
        )
    else:
        body = body.rstrip() + "\n\n# The paper's experiments (issue 5)\n\n" + section + "\n"
    results.write_text(body)
    print(f"updated {results} ({minutes:.1f} min)")


if __name__ == "__main__":
    main()

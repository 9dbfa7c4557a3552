"""Writes notebooks/02_train_and_compare.ipynb and 03_reproduce_paper.ipynb (no outputs).

python tools/make_notebooks.py
"""

from pathlib import Path

import nbformat as nbf

ROOT = Path(__file__).resolve().parents[1] / "notebooks"


def md(text: str) -> nbf.NotebookNode:
    return nbf.v4.new_markdown_cell(text.strip())


def code(text: str) -> nbf.NotebookNode:
    return nbf.v4.new_code_cell(text.strip())


def train_and_compare() -> nbf.NotebookNode:
    nb = nbf.v4.new_notebook()
    nb.cells = [
        md("""
# Train an agent, then compare it

A short MR-A3C run (paper Sec. IV-D) on a small task, then a Monte Carlo comparison
with the baselines on the same seeded episodes (`deepig.evaluate`). The sizes are set
small so that the test suite runs this notebook; raise `MINUTES` and `EPISODES` for
real numbers (see `docs/training.md` and `docs/evaluation.md`).
"""),
        code("""
from pathlib import Path
import tempfile
from IPython.display import Image, display
import deepig
from deepig import plots

MINUTES = 0.25      # training budget (wall clock)
EPISODES = 30       # evaluation episodes per method
TASK = dict(rows=5, cols=5, nt=40)  # a small task: 5x5 boxes, 40 steps
out = Path(tempfile.mkdtemp())
"""),
        md("## Train (two worker threads, progress lines every few seconds)"),
        code("""
trainer = deepig.Trainer(task="boxes", robots=1, threads=2, units=4, minutes=MINUTES,
                         out=out / "run", eval_interval=5, eval_episodes=20, **TASK)
policy = trainer.train()
print(f"{trainer.agent_steps:,} agent-steps, {trainer.updates:,} updates")
display(Image(filename=str(out / "run" / "learning_curve.png")))
"""),
        md("## Compare on the same seeded episodes"),
        code("""
ev = deepig.evaluate({"DeepIG (short run)": policy, "random": "random",
                      "smart_random": "smart_random", "meander": "meander"},
                     task="boxes", episodes=EPISODES, **TASK)
print(ev.table("meander"))
display(Image(filename=str(plots.plot_nrmse(ev, out / "nrmse.png"))))
"""),
        md("## Save, reload, and look at one episode"),
        code("""
policy.save(out / "agent.ckpt")
again = deepig.Policy.load(out / "agent.ckpt")
display(Image(filename=str(plots.plot_episode(again, out / "episode.png", seed=1, **TASK))))
"""),
    ]
    return nb


def reproduce_paper() -> nbf.NotebookNode:
    nb = nbf.v4.new_notebook()
    nb.cells = [
        md("""
# The paper's figures from the shipped agents

Every experiment of `RESULTS.md` (`deepig.experiments`), run here at a small size.
`deepig reproduce --episodes 1000` is the full-size command; each section says how long
its agent trained and on what.
"""),
        code("""
from pathlib import Path
import tempfile
from IPython.display import Image, Markdown, display
import deepig
from deepig import experiments

EPISODES = 10  # per method; 1000 in RESULTS.md
out = Path(tempfile.mkdtemp())
print("shipped agents:", deepig.pretrained_agents())
"""),
        md("## 1. One robot against the baselines (Figs. 6c-d)"),
        code("""
display(Markdown(experiments.headline(out, episodes=EPISODES)))
for task in ("boxes", "gaussian"):
    display(Image(filename=str(out / f"one_robot_{task}_nrmse.png")))
"""),
        md("## 2. Model-based: MB-DeepIG and the GP planners (Figs. 7a-c)"),
        code("""
display(Markdown(experiments.model_based(out, episodes=EPISODES)))
display(Image(filename=str(out / "model_based_boxes_entropy.png")))
"""),
        md("## 3. Real data: the terrain task"),
        code("""
display(Markdown(experiments.real_data(out, episodes=EPISODES)))
"""),
        md("## 4. Scalability (Fig. 9)"),
        code("""
display(Markdown(experiments.scalability(out, episodes=EPISODES)))
"""),
        md("## 5-6. Noise and time to map"),
        code("""
display(Markdown(experiments.noise(out, episodes=EPISODES)))
display(Markdown(experiments.time_to_map(out, episodes=EPISODES)))
"""),
    ]
    return nb


if __name__ == "__main__":
    for name, nb in (
        ("02_train_and_compare", train_and_compare()),
        ("03_reproduce_paper", reproduce_paper()),
    ):
        nb.metadata["kernelspec"] = {
            "name": "python3",
            "display_name": "Python 3",
            "language": "python",
        }
        nbf.write(nb, ROOT / f"{name}.ipynb")
        print(f"wrote {ROOT / name}.ipynb")

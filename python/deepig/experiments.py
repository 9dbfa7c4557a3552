"""The paper's experiments, from the shipped agents (paper Sec. V-VI; RESULTS.md).

Each experiment function runs :func:`deepig.evaluate` on the same seeded episodes for
every method, writes its JSON/CSV results and figures into ``out`` and returns a
Markdown section (the table, the figure links, and how the agents were trained).
An experiment whose shipped agent is missing says so in its section and still runs
the baselines. ``deepig reproduce`` runs them from the command line::

    deepig reproduce --episodes 1000 --out results/paper          # all of them
    deepig reproduce --only headline --episodes 200 --out results/demo   # make demo
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

from deepig import plots
from deepig.evaluate import DEFAULT_SEED, Evaluation, evaluate
from deepig.shipped import agent_name, available, curve_path, info, load_named

#: The paper's DeepIG / meander AUC ratios (Sec. V-B), which RESULTS.md's tables compare with.
PAPER_RATIO = {"boxes": 0.78, "gaussian": 0.85}
TARGET_RATIO = {"boxes": 0.75, "gaussian": 0.82}
#: The paper's lab run: steps until every cell was measured, N = 1, 2, 3 (Sec. V-E).
PAPER_TIME_TO_MAP = {1: 143, 2: 70, 3: 59}


def _agent(task: str, robots: int = 1, estimator: str = "mean") -> Optional[str]:
    name = agent_name(task, robots, estimator)
    return name if name in available() else None


def _trained(names: Sequence[Optional[str]]) -> str:
    lines = []
    for name in names:
        if name is None:
            continue
        i = info(name)
        warm = i.get("warm_start")
        extra = ""
        if warm and warm.get("included", True):
            extra = (
                f"; warm-started from `{warm['from']}`, whose {warm['env_steps']:,} agent-steps "
                f"({warm['wall_seconds'] / 60:.0f} min) are included"
            )
        elif warm:
            extra = (
                f", on top of the shipped `{warm['from']}` it started from "
                f"({warm['env_steps']:,} agent-steps, {warm['wall_seconds'] / 60:.0f} min)"
            )
        lines.append(
            f"- `{name}`: {i['env_steps']:,} agent-steps, {i['wall_seconds'] / 60:.0f} min of "
            f"MR-A3C on {i['trained_on']}{extra} (paper: 12-48 h on 36 cores)"
        )
    return "\n".join(lines)


def _missing(task: str, robots: int = 1, estimator: str = "mean") -> str:
    return (
        f"- no shipped agent `{agent_name(task, robots, estimator)}`: "
        f"train it with `bash tools/train_pretrained.sh {agent_name(task, robots, estimator)}`"
    )


def _figures(ev: Evaluation, out: Path, stem: str, entropy: bool = False) -> list[Path]:
    figs = [plots.plot_nrmse(ev, out / f"{stem}_nrmse.png")]
    if entropy:
        figs.append(plots.plot_entropy(ev, out / f"{stem}_entropy.png"))
    return figs


def _links(figs: Sequence[Path], out: Path) -> str:
    return "\n".join(f"![{f.stem}]({f.relative_to(out)})" for f in figs)


def headline(out: Path, episodes: int = 1000, seed: int = DEFAULT_SEED, **kw: Any) -> str:
    """Experiment 1 (Sec. V-B): one robot on boxes and Gaussian fields, DeepIG against
    random, smart random, meander and the oracle; the AUC ratio to the meander."""
    parts = ["## 1. One robot: DeepIG against the baselines (paper Sec. V-B)\n"]
    summary = [
        "| task | DeepIG / meander | paper | target | oracle / meander (ceiling) |",
        "|---|---:|---:|---:|---:|",
    ]
    names = []
    for task in ("boxes", "gaussian"):
        agent = _agent(task)
        names.append(agent)
        methods: dict[str, Any] = {}
        if agent:
            methods["DeepIG"] = load_named(agent)
        for p in ("random", "smart_random", "meander", "oracle"):
            methods[p] = p
        ev = evaluate(methods, task=task, episodes=episodes, seed=seed, **kw)
        ev.save(out / f"one_robot_{task}.json")
        figs = _figures(ev, out, f"one_robot_{task}")
        parts += [f"### {task}\n", ev.table("meander"), "", _links(figs, out), ""]
        oracle = ev.ratio("oracle", "meander")
        if agent:
            r = ev.ratio("DeepIG", "meander")
            met = "met" if r <= TARGET_RATIO[task] else "**missed**"
            summary.append(
                f"| {task} | {r:.2f} ({met}) | {PAPER_RATIO[task]:.2f} | "
                f"<= {TARGET_RATIO[task]:.2f} | {oracle:.2f} |"
            )
        else:
            summary.append(
                f"| {task} | no agent | {PAPER_RATIO[task]:.2f} | "
                f"<= {TARGET_RATIO[task]:.2f} | {oracle:.2f} |"
            )
    trained = _trained(names) or ""
    missing = "\n".join(_missing(t) for t, a in zip(("boxes", "gaussian"), names) if a is None)
    parts += ["### Ratios\n", "\n".join(summary), "", trained, missing, ""]
    parts.append(
        "The oracle knows the field and plans 4 moves ahead (not deployable): its "
        "ratio shows how far below the meander an informed planner gets.\n"
    )
    return "\n".join(p for p in parts if p is not None)


def model_based(out: Path, episodes: int = 1000, seed: int = DEFAULT_SEED, **kw: Any) -> str:
    """Experiment 2 (Sec. V-C): DeepIG, MB-DeepIG, gp_entropy, gp_mi, scored with the
    GP estimate, plus the posterior entropy."""
    parts = [
        "## 2. Model-based: MB-DeepIG against the GP planners (paper Sec. V-C)\n",
        "Every method is scored with the GP posterior mean as the estimate "
        '(`estimator="gp"`, hyperparameters fitted on fresh fields of the task).\n',
    ]
    names: list[Optional[str]] = []
    for task in ("boxes", "gaussian"):
        parts.append(_model_based_task(task, out, episodes, seed, names, **kw))
    parts.append(_trained(names))
    return "\n".join(parts) + "\n"


def _model_based_task(
    task: str,
    out: Path,
    episodes: int,
    seed: int,
    names: list,
    stem: str = "model_based",
    **kw: Any,
) -> str:
    deep, mb = _agent(task), _agent(task, 1, "gp")
    names += [deep, mb]
    methods: dict[str, Any] = {}
    if deep:
        methods["DeepIG"] = load_named(deep)
    if mb:
        methods["MB-DeepIG"] = load_named(mb)
    methods["gp_entropy"] = "gp_entropy"
    methods["gp_mi"] = "gp_mi"
    methods["meander"] = "meander"
    ev = evaluate(
        methods, task=task, episodes=episodes, seed=seed, estimator="gp", entropy=True, **kw
    )
    ev.save(out / f"{stem}_{task}.json")
    figs = _figures(ev, out, f"{stem}_{task}", entropy=True)
    lines = [f"### {task}\n", ev.table("meander"), ""]
    if mb:
        best_gp = min(ev["gp_entropy"].auc_mean, ev["gp_mi"].auc_mean)
        met = "met" if ev["MB-DeepIG"].auc_mean < best_gp else "**missed**"
        lines.append(
            f"Target MB-DeepIG below both GP planners: {met} "
            f"({ev['MB-DeepIG'].auc_mean:.1f} vs {best_gp:.1f}).\n"
        )
    else:
        lines.append(_missing(task, 1, "gp") + "\n")
    if not deep:
        lines.append(_missing(task) + "\n")
    lines.append(_links(figs, out))
    return "\n".join(lines) + "\n"


def real_data(out: Path, episodes: int = 1000, seed: int = DEFAULT_SEED, **kw: Any) -> str:
    """Experiment 3: a real measured field (the terrain task), the methods of 2."""
    names: list[Optional[str]] = []
    body = _model_based_task("terrain", out, episodes, seed, names, stem="real_data", **kw)
    return (
        "\n".join(
            [
                "## 3. Real data: the Jacksboro fault elevation model (paper Sec. V-E analogue)\n",
                "The `terrain` task (`deepig.datasets`): random 80 x 80 windows of the USGS "
                "elevation raster that matplotlib ships, block-averaged onto the 10 x 10 grid.\n",
                body,
                _trained(names),
            ]
        )
        + "\n"
    )


def scalability(out: Path, episodes: int = 1000, seed: int = DEFAULT_SEED, **kw: Any) -> str:
    """Experiment 4 (Sec. V-D): N = 1..4 robots on boxes; AUC and collision rate per N."""
    rows = [
        "| N | DeepIG actions | DeepIG AUC | collision rate | collisions/episode | "
        "meander AUC | smart_random AUC |",
        "|---:|---|---:|---:|---:|---:|---:|",
    ]
    names: list[Optional[str]] = []
    curves: dict[str, Path] = {}
    aucs: dict[str, list[tuple[int, float, float]]] = {}
    for n in (1, 2, 3, 4):
        agent = _agent("boxes", n)
        names.append(agent)
        methods: dict[str, Any] = {"meander": "meander", "smart_random": "smart_random"}
        if agent:
            # The network as the paper runs it, and (N >= 2) with the collision shield.
            policy = load_named(agent).with_shield(False)
            methods = {"DeepIG": policy, **methods}
            if n >= 2:  # the same network with the collision shield (docs/semantics.md)
                methods["DeepIG + shield"] = policy.with_shield()
                methods["DeepIG + shield (positions)"] = policy.with_shield(rule="positions")

            curves[f"N={n}"] = curve_path(agent)
        ev = evaluate(methods, task="boxes", robots=n, episodes=episodes, seed=seed, **kw)
        ev.save(out / f"scalability_n{n}.json")
        if agent:
            # Greedy robots with identical observations (two on one cell) act identically
            # forever; sampled actions break that symmetry, so both are reported.
            sampled = evaluate(
                {"DeepIG": methods["DeepIG"]},
                task="boxes",
                robots=n,
                episodes=episodes,
                seed=seed,
                greedy=False,
                **kw,
            )
            sampled.save(out / f"scalability_n{n}_sampled.json")
            modes = [("greedy", ev["DeepIG"]), ("sampled", sampled["DeepIG"])]
            if n >= 2:
                modes.append(("greedy + shield", ev["DeepIG + shield"]))
                modes.append(("greedy + decentralised shield", ev["DeepIG + shield (positions)"]))
            trained = agent_name("boxes", n, shield=True)
            if n >= 2 and trained in available():
                # The network trained through the shield (it acts with it).
                names.append(trained)
                through_policy = load_named(trained)
                through = evaluate(
                    {
                        "DeepIG": through_policy,
                        "decentralised": through_policy.with_shield(rule="positions"),
                    },
                    task="boxes",
                    robots=n,
                    episodes=episodes,
                    seed=seed,
                    **kw,
                )
                through.save(out / f"scalability_n{n}_trained_shield.json")
                modes.append(("trained through the shield, greedy", through["DeepIG"]))
                modes.append(
                    (
                        "trained through the shield, greedy + decentralised shield",
                        through["decentralised"],
                    )
                )
            for mode, d in modes:
                aucs.setdefault(mode, []).append((n, d.auc_mean, d.collision_rate))
                rows.append(
                    f"| {n} | {mode} | {d.auc_mean:.1f} ± {d.auc_std:.1f} | "
                    f"{100 * d.collision_rate:.1f}% | {d.collisions_per_episode:.3f} | "
                    f"{ev['meander'].auc_mean:.1f} | "
                    f"{ev['smart_random'].auc_mean:.1f} |"
                )
        else:
            rows.append(
                f"| {n} | | no agent | | | {ev['meander'].auc_mean:.1f} | "
                f"{ev['smart_random'].auc_mean:.1f} |"
            )
    parts = ["## 4. Scalability: N = 1-4 robots on boxes (paper Sec. V-D)\n", "\n".join(rows), ""]
    for mode, got in aucs.items():
        said = []
        if len(got) >= 2:
            falls = all(b[1] < a[1] for a, b in zip(got, got[1:]))
            verdict = "yes" if falls else "**no**"
            said.append(f"AUC falls with every added robot (target): {verdict}")
        four = [c for n, _, c in got if n == 4]
        if four:
            ok = "met" if four[0] <= 0.04 else "**missed**"
            said.append(
                f"collision rate at N = 4: {100 * four[0]:.1f}% (target <= 4%, aim 2%: {ok})"
            )
        parts.append(f"- {mode} actions: " + "; ".join(said) + ".")
    parts.append("")
    if curves:
        fig = plots.plot_learning_curves(
            curves,
            out / "scalability_learning_curves.png",
            title="MR-A3C learning curves, boxes",
            x="env_steps",
        )
        parts.append(_links([fig], out))
    parts.append(_trained(names))
    parts += [_missing("boxes", n) for n, a in zip((1, 2, 3, 4), names) if a is None]
    return "\n".join(parts) + "\n"


def noise(out: Path, episodes: int = 1000, seed: int = DEFAULT_SEED, **kw: Any) -> str:
    """Experiment 5 (Sec. VI): noise-free agents evaluated with noise 0.05 A and 0.1 A."""
    rows = [
        "| task | noise_std | DeepIG AUC | meander AUC | DeepIG / meander |",
        "|---|---:|---:|---:|---:|",
    ]
    names = []
    for task in ("boxes", "gaussian"):
        agent = _agent(task)
        names.append(agent)
        for frac in (0.0, 0.05, 0.1):
            methods: dict[str, Any] = {"meander": "meander"}
            if agent:
                methods["DeepIG"] = load_named(agent)
            amplitude = 4.0
            ev = evaluate(
                methods, task=task, episodes=episodes, seed=seed, noise_std=frac * amplitude, **kw
            )
            ev.save(out / f"noise_{task}_{frac:g}.json")
            d = f"{ev['DeepIG'].auc_mean:.1f}" if agent else "no agent"
            ratio = f"{ev.ratio('DeepIG', 'meander'):.2f}" if agent else ""
            rows.append(f"| {task} | {frac:g} A | {d} | {ev['meander'].auc_mean:.1f} | {ratio} |")
    return (
        "\n".join(
            [
                "## 5. Robustness to measurement noise (paper Sec. VI)\n",
                "Agents trained without noise; A = 4.\n",
                "\n".join(rows),
                "",
                _trained(names),
            ]
        )
        + "\n"
    )


def time_to_map(out: Path, episodes: int = 1000, seed: int = DEFAULT_SEED, **kw: Any) -> str:
    """Experiment 6 (Sec. V-E lab run): steps until every cell is measured, N = 1, 2, 3."""
    rows = [
        "| N | DeepIG steps to map all (covered) | meander | paper (lab) |",
        "|---:|---:|---:|---:|",
    ]
    names = []
    for n in (1, 2, 3):
        agent = _agent("boxes", n)
        names.append(agent)
        methods: dict[str, Any] = {"meander": "meander"}
        if agent:
            methods["DeepIG"] = load_named(agent)
        ev = evaluate(methods, task="boxes", robots=n, episodes=episodes, seed=seed, **kw)

        def cell(m: Any) -> str:
            if m.covered_share == 0:
                return "never in nt steps"
            return f"{m.cover_steps_mean:.1f} ({100 * m.covered_share:.1f}%)"

        d = cell(ev["DeepIG"]) if agent else "no agent"
        rows.append(f"| {n} | {d} | {cell(ev['meander'])} | {PAPER_TIME_TO_MAP[n]} |")
    return (
        "\n".join(
            [
                "## 6. Time to map every cell (paper's lab run)\n",
                "Steps until every cell of the 10 x 10 grid was measured (mean over the "
                "episodes that got there within nt = 140 steps; share of those).\n",
                "\n".join(rows),
                "",
                _trained(names),
            ]
        )
        + "\n"
    )


EXPERIMENTS: dict[str, Callable[..., str]] = {
    "headline": headline,
    "model_based": model_based,
    "real_data": real_data,
    "scalability": scalability,
    "noise": noise,
    "time_to_map": time_to_map,
}


def reproduce(
    out: Path,
    only: Optional[Sequence[str]] = None,
    episodes: int = 1000,
    seed: int = DEFAULT_SEED,
    **kw: Any,
) -> str:
    """Runs the experiments (all, or ``only``), writes ``out/RESULTS.md``; returns it."""
    names = list(only or EXPERIMENTS)
    unknown = [n for n in names if n not in EXPERIMENTS]
    if unknown:
        raise ValueError(f"only: unknown experiment(s) {unknown}; known: {list(EXPERIMENTS)}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    sections = []
    for name in names:
        start = time.perf_counter()
        print(f"[{name}] running ({episodes} episodes per method) ...", flush=True)
        sections.append(EXPERIMENTS[name](out, episodes=episodes, seed=seed, **kw))
        print(f"[{name}] done in {time.perf_counter() - start:.0f} s", flush=True)
    text = (
        f"Episodes per method: {episodes}, seeds {seed}..{seed + episodes - 1} "
        f"(the same for every method).\n\n" + "\n".join(sections)
    )
    (out / "RESULTS.md").write_text(text)
    return text

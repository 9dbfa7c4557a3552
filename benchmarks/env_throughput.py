"""Environment throughput benchmark: agent-steps per second of every DeepIG front end.

An *agent-step* is one robot taking one step with its observation rendered, so one
step of a batch of B environments with N robots counts B * N agent-steps. Measured on a
10x10 grid with N = 4 robots and the default 42x42 observations, with random actions
that are generated before any timing starts:

1. ``deepig.VecEnv`` stepped on 1 thread,
2. ``deepig.VecEnv`` stepped on 2 threads (same batch size B),
3. ``deepig.parallel_env`` (the PettingZoo dict API, one environment, reset whenever
   the agents list empties),
4. the plain-NumPy reference ``ReferenceEnv`` from ``tests/numpy_reference.py`` (one
   environment, reset on a boxes field with distinct random starts whenever it
   truncates).

Every method is warmed up first; then the methods are timed in interleaved rounds
(A, B, C, D, A, B, C, D, ...) of about ``--seconds`` each, so that machine noise hits
all of them alike, and the median round of each method is reported (``--stat best``
reports the fastest round instead).

Usage::

    python benchmarks/env_throughput.py              # full run (3 rounds x 3 s each)
    python benchmarks/env_throughput.py --quick      # smoke run (1 round x 0.3 s)
    python benchmarks/env_throughput.py --markdown   # tables as Markdown
    python benchmarks/env_throughput.py --sweep 16,64,256,1024  # VecEnv batch sizes
"""

from __future__ import annotations

import argparse
import itertools
import os
import platform
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional

import deepig
import numpy as np

_TESTS_DIR = Path(__file__).resolve().parent.parent / "tests"
if str(_TESTS_DIR) not in sys.path:
    sys.path.insert(0, str(_TESTS_DIR))

from numpy_reference import ReferenceEnv  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cpu import cpu_name  # noqa: E402

#: Target: VecEnv on 2 threads reaches at least this many agent-steps per second.
TARGET_AGENT_STEPS = 1_000_000
#: Target: VecEnv on 2 threads is at least this many times faster than the reference.
TARGET_SPEEDUP_VS_REFERENCE = 50.0

#: Random actions (and reset fields/starts) pre-generated per method, cycled through.
ACTION_POOL = 256
FIELD_POOL = 16


@dataclass
class Method:
    """One benchmarked front end: a zero-argument step function and its batch size."""

    name: str
    agents_per_step: int
    step: Callable[[], None]
    rates: list[float] = field(default_factory=list)

    def rate(self, stat: str) -> float:
        """The reported agent-steps/s over all rounds: ``median`` or ``best``."""
        return max(self.rates) if stat == "best" else statistics.median(self.rates)


def _time_loop(step: Callable[[], None], seconds: float) -> tuple[int, float]:
    """Calls ``step`` until ``seconds`` have passed; returns (calls, elapsed seconds)."""
    calls = 0
    start = time.perf_counter()
    deadline = start + seconds
    while True:
        step()
        calls += 1
        now = time.perf_counter()
        if now >= deadline:
            return calls, now - start


def _cycle_step(fn: Callable[[object], object], pool: list) -> Callable[[], None]:
    """A step function that calls ``fn`` on the next element of ``pool``, cyclically."""
    it = itertools.cycle(pool)

    def step() -> None:
        fn(next(it))

    return step


def make_vec_env(config: dict, num_envs: int, num_threads: int, rng: np.random.Generator) -> Method:
    """``deepig.VecEnv`` (autoreset on) fed a pool of random (B, N) int32 actions."""
    env = deepig.VecEnv(num_envs=num_envs, num_threads=num_threads, **config)
    env.reset(seed=0)
    n = env.num_robots
    pool = list(rng.integers(0, deepig.NUM_ACTIONS, (ACTION_POOL, num_envs, n), dtype=np.int32))
    return Method(
        f"VecEnv B={num_envs}, {num_threads} thread{'s' if num_threads > 1 else ''}",
        num_envs * n,
        _cycle_step(env.step, pool),
    )


def make_parallel_env(config: dict, rng: np.random.Generator) -> Method:
    """``deepig.parallel_env``: one world through the PettingZoo dict API."""
    env = deepig.parallel_env(**config)
    env.reset(seed=0)
    agents = list(env.possible_agents)
    raw = rng.integers(0, deepig.NUM_ACTIONS, (ACTION_POOL, len(agents)))
    pool = [{a: int(v) for a, v in zip(agents, row)} for row in raw]
    it = itertools.cycle(pool)

    def step() -> None:
        if not env.agents:
            env.reset()
        env.step(next(it))

    return Method("parallel_env (PettingZoo)", len(agents), step)


def make_reference(config: dict, rng: np.random.Generator) -> Method:
    """The NumPy ``ReferenceEnv``, reset on boxes fields with random distinct starts."""
    rows, cols, n = config["rows"], config["cols"], config["num_robots"]
    fields_env = deepig.VecEnv(num_envs=FIELD_POOL, num_threads=1, **config)
    fields_env.reset(seed=12345)
    fields = [fields_env.field(i) for i in range(FIELD_POOL)]
    starts = [
        np.stack(np.divmod(rng.choice(rows * cols, n, replace=False), cols), axis=1)
        for _ in range(FIELD_POOL)
    ]
    resets = itertools.cycle(list(zip(fields, starts)))
    env = ReferenceEnv(
        rows,
        cols,
        n,
        nt=config["nt"],
        obs_height=config["obs_height"],
        obs_width=config["obs_width"],
    )
    env.reset(*next(resets))
    actions = itertools.cycle(list(rng.integers(0, deepig.NUM_ACTIONS, (ACTION_POOL, n))))

    def step() -> None:
        truncated = env.step(next(actions))[4]
        if truncated:
            env.reset(*next(resets))

    return Method("NumPy ReferenceEnv", n, step)


def run_rounds(methods: list[Method], seconds: float, rounds: int, warmup: float) -> None:
    """Warms every method up, then times interleaved rounds into ``Method.rates``."""
    sys.stdout.flush()  # keep stdout and the stderr progress lines in order
    for m in methods:
        _time_loop(m.step, warmup)
    for r in range(rounds):
        for m in methods:
            _time_loop(m.step, min(0.1 * seconds, 0.2))  # refill caches after a switch
            calls, elapsed = _time_loop(m.step, seconds)
            m.rates.append(calls * m.agents_per_step / elapsed)
        done = ", ".join(f"{m.name} {m.rates[-1]:,.0f}" for m in methods)
        print(f"  round {r + 1}/{rounds}: {done}", file=sys.stderr, flush=True)


def _cache_info() -> str:
    """Data/unified cache sizes of CPU 0 as the OS reports them (e.g. ``L2 512K, L3 8192K``)."""
    parts = []
    for index in sorted(Path("/sys/devices/system/cpu/cpu0/cache").glob("index*")):
        try:
            kind = (index / "type").read_text().strip()
            if kind == "Instruction":
                continue
            level = (index / "level").read_text().strip()
            size = (index / "size").read_text().strip()
            shared = (index / "shared_cpu_list").read_text().strip()
        except OSError:
            continue
        parts.append(f"L{level} {size} (CPUs {shared})")
    return ", ".join(parts) or "unknown"


class CpuMonitor:
    """Measures how busy the CPUs were with *other* processes while benchmarking.

    Reads the system-wide busy time from ``/proc/stat`` and subtracts this process's own
    CPU time, so a concurrent build or test run that skews the numbers gets reported.
    """

    def __init__(self) -> None:
        """Starts measuring."""
        self._start = self._sample()

    @staticmethod
    def _sample() -> Optional[tuple[float, float, float]]:
        try:
            with open("/proc/stat", encoding="utf-8") as f:
                fields = [int(x) for x in f.readline().split()[1:]]
        except (OSError, ValueError):
            return None
        hz = os.sysconf("SC_CLK_TCK")
        busy = (sum(fields[:8]) - fields[3] - fields[4]) / hz  # all but idle and iowait
        own = os.times()
        return time.perf_counter(), busy, own.user + own.system

    def background_cpus(self) -> Optional[float]:
        """Average number of CPUs other processes kept busy since the start (or None)."""
        end = self._sample()
        if self._start is None or end is None or end[0] <= self._start[0]:
            return None
        wall = end[0] - self._start[0]
        other = (end[1] - self._start[1]) - (end[2] - self._start[2])
        return max(other, 0.0) / wall


def machine_info() -> list[tuple[str, str]]:
    """CPU model, core counts, load, and Python / numpy / deepig versions."""
    cpu = cpu_name()
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "n/a"
    return [
        ("CPU", cpu),
        ("caches", _cache_info()),
        ("nproc", f"{usable} (os.cpu_count() = {os.cpu_count()})"),
        ("load average", load),
        ("Python", f"{platform.python_implementation()} {platform.python_version()}"),
        ("numpy", np.__version__),
        ("deepig", getattr(deepig, "__version__", "unknown")),
        ("platform", platform.platform()),
    ]


def _table(headers: list[str], rows: list[list[str]], markdown: bool) -> str:
    """Renders rows as an aligned plain-text table or a Markdown table."""
    if markdown:
        lines = [
            "| " + " | ".join(headers) + " |",
            "|" + "|".join("---" if i == 0 else "---:" for i in range(len(headers))) + "|",
        ]
        lines += ["| " + " | ".join(r) + " |" for r in rows]
        return "\n".join(lines)
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(headers)]

    def fmt(cells: list[str]) -> str:
        return "  ".join(
            c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths))
        )

    return "\n".join([fmt(headers), fmt(["-" * w for w in widths])] + [fmt(r) for r in rows])


def _heading(text: str, markdown: bool) -> str:
    return f"\n### {text}\n" if markdown else f"\n{text}\n{'=' * len(text)}"


def report_background(monitor: CpuMonitor, md: bool) -> None:
    """Prints how many CPUs other processes used during the timed rounds."""
    busy = monitor.background_cpus()
    if busy is None:
        return
    note = ""
    if busy > 0.1:
        note = " -- WARNING: other processes competed for the CPUs; rerun on an idle machine"
    text = f"Background CPU use by other processes during the run: {busy:.2f} CPUs{note}"
    print(f"\n{'> ' if md else ''}{text}")


def report_main(methods: list[Method], stat: str, args: argparse.Namespace) -> None:
    """Prints the main throughput table, the ratios and the targets."""
    vec1, vec2, par, ref = methods
    md = args.markdown
    rates = {m.name: m.rate(stat) for m in methods}
    r_ref = rates[ref.name]
    print(_heading("Agent-steps per second", md))
    print(
        f"{args.rows}x{args.cols} grid, N = {args.num_robots} robots, "
        f"{args.obs}x{args.obs} observations, random actions; {args.rounds} interleaved "
        f"round(s) of {args.seconds:g} s per method, {stat} round reported.\n"
    )
    rows = [
        [
            m.name,
            f"{rates[m.name]:,.0f}",
            f"{min(m.rates):,.0f} - {max(m.rates):,.0f}",
            f"{rates[m.name] / r_ref:,.1f}x",
        ]
        for m in methods
    ]
    print(_table(["Method", "agent-steps/s", "range over rounds", "vs NumPy reference"], rows, md))

    r1, r2, rp = rates[vec1.name], rates[vec2.name], rates[par.name]
    print(_heading("Ratios", md))
    ratios = [
        ["VecEnv 2 threads / VecEnv 1 thread", f"{r2 / r1:,.2f}x"],
        ["VecEnv 2 threads / NumPy reference", f"{r2 / r_ref:,.1f}x"],
        ["VecEnv 2 threads / parallel_env", f"{r2 / rp:,.1f}x"],
        ["parallel_env / NumPy reference", f"{rp / r_ref:,.1f}x"],
    ]
    print(_table(["Ratio", "value"], ratios, md))

    print(_heading("Targets", md))
    targets = [
        [
            "VecEnv 2 threads >= 1,000,000 agent-steps/s",
            f"{r2:,.0f}",
            "PASS" if r2 >= TARGET_AGENT_STEPS else "MISS",
        ],
        [
            f"VecEnv 2 threads >= {TARGET_SPEEDUP_VS_REFERENCE:g}x NumPy reference",
            f"{r2 / r_ref:,.1f}x",
            "PASS" if r2 / r_ref >= TARGET_SPEEDUP_VS_REFERENCE else "MISS",
        ],
    ]
    print(_table(["Target", "measured", "result"], targets, md))


def report_sweep(results: dict[int, tuple[Method, Method]], stat: str, md: bool) -> None:
    """Prints VecEnv agent-steps/s at 1 and 2 threads for every swept batch size."""
    print(_heading(f"VecEnv batch-size sweep ({stat} round)", md))
    rows = []
    for b, (m1, m2) in results.items():
        r1, r2 = m1.rate(stat), m2.rate(stat)
        rows.append([str(b), f"{r1:,.0f}", f"{r2:,.0f}", f"{r2 / r1:,.2f}x"])
    print(_table(["B", "1 thread", "2 threads", "2 / 1"], rows, md))


def parse_args(argv: Optional[list[str]] = None) -> argparse.Namespace:
    """Command-line options."""
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--num-envs",
        type=int,
        default=128,
        help="batch size B of both VecEnv runs (default 128: its 3.6 MB of "
        "observations stay in an 8 MB L3 cache)",
    )
    p.add_argument(
        "--seconds", type=float, default=3.0, help="timed seconds per method per round (default 3)"
    )
    p.add_argument("--rounds", type=int, default=3, help="interleaved rounds (default 3)")
    p.add_argument(
        "--stat",
        choices=("median", "best"),
        default="median",
        help="which round to report per method (default median)",
    )
    p.add_argument(
        "--quick", action="store_true", help="smoke run: 0.3 s per measurement, one round"
    )
    p.add_argument("--markdown", action="store_true", help="print tables as Markdown")
    p.add_argument(
        "--sweep",
        type=str,
        default=None,
        metavar="B1,B2,...",
        help="also time VecEnv at 1 and 2 threads for these batch sizes",
    )
    p.add_argument("--rows", type=int, default=10)
    p.add_argument("--cols", type=int, default=10)
    p.add_argument("--num-robots", type=int, default=4)
    p.add_argument("--obs", type=int, default=42, help="observation height and width")
    args = p.parse_args(argv)
    if args.quick:
        args.seconds, args.rounds = 0.3, 1
    if args.seconds <= 0 or args.rounds < 1 or args.num_envs < 1:
        p.error("--seconds must be > 0, --rounds and --num-envs >= 1")
    return args


def main(argv: Optional[list[str]] = None) -> None:
    """Runs the benchmark and prints machine info and the tables."""
    args = parse_args(argv)
    config = dict(
        rows=args.rows,
        cols=args.cols,
        num_robots=args.num_robots,
        nt=140,
        obs_height=args.obs,
        obs_width=args.obs,
        generator="boxes",
    )
    rng = np.random.default_rng(0)
    warmup = min(1.0, 0.5 * args.seconds)

    print(_heading("Machine", args.markdown))
    info = machine_info()
    if args.markdown:
        print("; ".join(f"{k}: {v}" for k, v in info))
    else:
        for k, v in info:
            print(f"{k:>13}: {v}")

    methods = [
        make_vec_env(config, args.num_envs, 1, rng),
        make_vec_env(config, args.num_envs, 2, rng),
        make_parallel_env(config, rng),
        make_reference(config, rng),
    ]
    monitor = CpuMonitor()
    run_rounds(methods, args.seconds, args.rounds, warmup)
    report_main(methods, args.stat, args)
    report_background(monitor, args.markdown)

    if args.sweep:
        sizes = [int(s) for s in args.sweep.split(",") if s.strip()]
        sweep = {
            b: (make_vec_env(config, b, 1, rng), make_vec_env(config, b, 2, rng)) for b in sizes
        }
        monitor = CpuMonitor()
        run_rounds([m for pair in sweep.values() for m in pair], args.seconds, args.rounds, warmup)
        report_sweep(sweep, args.stat, args.markdown)
        report_background(monitor, args.markdown)


if __name__ == "__main__":
    main()

"""Distributed MR-A3C on Ray: the paper's Fig. 5 spread over machines.

One Ray actor, the *parameter server*, holds the global network and the shared Adam
(C++ :class:`deepig._core.ParameterServer`), the update counters, the learning curve and
the checkpoints. ``workers`` worker actors each own a C++
:class:`deepig._core.GradientWorker` (``units`` basic units of N robots and a local
network). A worker loops on its own, never waiting for the others: it pulls the current
parameters, runs one rollout, and pushes the clipped gradient, which the server applies
with one shared-Adam step. The loss, BPTT, clipping, Adam, initialisation, learning-curve
rows and checkpoint format are the local trainer's (:class:`deepig.Trainer`).

Fault tolerance: workers are created with ``max_restarts`` / ``max_task_retries``, so a
worker whose process dies is restarted by Ray and its loop re-submitted; one that cannot
be restarted any more is replaced by the driver. The server checkpoints every
``checkpoint_minutes`` (and at the end, and on Ctrl-C); a new job given ``resume=`` that
checkpoint continues the network, the optimiser and the counters, and the environment
options the local trainer carries over (``deepig.train.RESUME_CARRIED``). A server restarted by
Ray reloads its own latest checkpoint.

See docs/distributed.md for running it on a multi-machine cluster.
"""

from __future__ import annotations

import json
import sys
import threading
import time
import uuid
import warnings
from pathlib import Path
from typing import Any, Callable, Optional, Union

import numpy as np

from deepig import _core
from deepig._checks import check_float, check_int
from deepig.config import config_dict, make_config
from deepig.curves import plot_run_curve
from deepig.datasets import task_fields
from deepig.policy import Policy
from deepig.train import (
    EXTRA_OPTIONS,
    TABLE_I,
    RunFiles,
    check_option,
    check_run_arguments,
    make_out_dir,
    out_lock,
    progress_callback,
    run_metadata,
    run_options,
)

#: The most Ray worker actors one trainer starts.
MAX_WORKERS = 4096

#: Table I's options of the parameter server's Adam, and (the rest) of a worker's rollout.
_ADAM_OPTIONS = _core.adam_option_names()
_ROLLOUT_OPTIONS = tuple(k for k in TABLE_I if k not in _ADAM_OPTIONS)
_MASK64 = (1 << 64) - 1


def _require_ray() -> Any:
    try:
        import ray
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(
            "deepig.distributed needs Ray: pip install torch==2.13.0 'ray[rllib]'"
        ) from e
    return ray


def _mix_seed(*parts: int) -> int:
    """A 64-bit seed from several integers (SplitMix64 finaliser over each)."""
    h = 0x9E3779B97F4A7C15
    for p in parts:
        h = (h ^ (int(p) & _MASK64)) * 0xBF58476D1CE4E5B9 & _MASK64
        h = (h ^ (h >> 27)) * 0x94D049BB133111EB & _MASK64
        h ^= h >> 31
    return h


def _rebuild_config(env: dict[str, Any], task: str, dataset: Any = None) -> _core.Config:
    """The driver's config in another process: plain fields plus the rasters (sent with
    the spec: a task registered in the driver is unknown in the workers' processes)."""
    fields = dict(env)
    if dataset is None and env.get("generator") == "dataset":
        dataset = task_fields(task).get("dataset")
    if dataset is not None:
        fields["dataset"] = dataset
    return make_config(**fields)


def worker_seed(seed: int, index: int, incarnation: int, start_updates: int) -> int:
    """The seed of a worker's streams.

    The first incarnation of a fresh job uses ``seed`` itself, so worker ``i`` sees the
    same environments and action streams as the local trainer's thread ``i``; a restarted
    or replaced worker, or any worker of a resumed job, gets new streams.
    """
    if incarnation == 0 and start_updates == 0:
        return int(seed)
    return _mix_seed(seed, index, incarnation, start_updates)


class ParameterServerActor:
    """The Ray actor holding the global network, shared Adam, counters, curve, checkpoints.

    Runs as a threaded actor: pushes from different workers are applied concurrently (the
    C++ server is locked tensor by tensor and releases the GIL), and evaluations or
    checkpoints do not block them.
    """

    def __init__(self, spec: dict[str, Any], resume: Optional[str]) -> None:
        """``spec`` is the job description built by :class:`DistributedTrainer`."""
        import ray

        self.spec = spec
        env = _rebuild_config(spec["env"], spec["task"], spec.get("dataset"))
        self.env_config = env
        adam = {k: spec["adam"][k] for k in _ADAM_OPTIONS}
        self.server = _core.ParameterServer(
            env.obs_height, env.obs_width, seed=spec["seed"], metadata=spec["metadata"], **adam
        )
        out = spec.get("out")
        self.curve_path = Path(out) / "learning_curve.csv" if out else None
        self.checkpoint_path = Path(out) / "checkpoint.ckpt" if out else None
        with warnings.catch_warnings():  # Ray's own use of a deprecated property
            warnings.simplefilter("ignore")
            reconstructed = ray.get_runtime_context().was_current_actor_reconstructed
        if reconstructed and self.checkpoint_path is not None and self.checkpoint_path.exists():
            self.server.resume(str(self.checkpoint_path))  # Ray restarted this server
        elif resume is not None:
            self.server.resume(str(resume))
        self.lock = threading.Lock()
        self.wall_offset = self.server.wall_seconds
        self.start_updates = self.server.updates
        self.start_steps = self.server.env_steps
        self.start_time: Optional[float] = None
        self.end_wall: Optional[float] = None  # frozen by finish()
        self.last_eval = self.last_checkpoint = 0.0
        self.stopped = False
        self.updates_by_worker: dict[int, int] = {}
        self.incarnations: dict[int, int] = {}
        self.last_loss: dict[int, float] = {}
        self.rows: list[dict[str, Any]] = []
        # The local trainer's curve (held-out seeds, columns): its first six columns, as
        # the workers do not collect the training statistics.
        self.curve = _core.LearningCurve(
            env,
            spec["eval_episodes"],
            str(self.curve_path) if self.curve_path is not None else "",
            training_stats=False,
        )
        self.curve.start(self.wall_offset, self.start_steps)

    # Worker side -------------------------------------------------------------------
    def register(self, index: int) -> tuple[int, int]:
        """A worker (re)starting: returns (its incarnation, the updates at job start)."""
        with self.lock:
            incarnation = self.incarnations.get(index, 0)
            self.incarnations[index] = incarnation + 1
            self.updates_by_worker.setdefault(index, 0)
        return incarnation, self.start_updates

    def pull(self) -> Optional[np.ndarray]:
        """The current parameters, or None once training has stopped."""
        if self.stopped:
            return None
        return self.server.params()

    def push(
        self, index: int, grad: np.ndarray, agent_steps: int, episodes: int, loss: float
    ) -> Optional[np.ndarray]:
        """Applies one worker's gradient; returns the fresh parameters for its next
        rollout (a pull in the same round trip), or None once training has stopped."""
        if self.stopped:
            return None
        self.server.apply(grad, agent_steps, episodes)
        with self.lock:
            self.updates_by_worker[index] = self.updates_by_worker.get(index, 0) + 1
            self.last_loss[index] = float(loss)
        return self.pull()

    # Driver side -------------------------------------------------------------------
    def _wall(self) -> float:
        if self.end_wall is not None:
            return self.end_wall
        elapsed = time.monotonic() - self.start_time if self.start_time is not None else 0.0
        return self.wall_offset + elapsed

    def _evaluate(self, wall: Optional[float] = None) -> dict[str, Any]:
        """One curve row at ``wall`` seconds (default: now)."""
        wall = self._wall() if wall is None else wall
        row = self.curve.record(
            self.server.params(), wall, self.server.env_steps, self.server.updates
        )
        row = {k: row[k] for k in self.curve.header.split(",")}
        with self.lock:
            self.rows.append(row)
        return row

    def _save(self) -> None:
        if self.checkpoint_path is not None:
            self.server.wall_seconds = self._wall()
            self.server.save(str(self.checkpoint_path))

    def start(self) -> dict[str, Any]:
        """Starts the clocks and writes the first learning-curve row."""
        self.start_time = time.monotonic()
        self.last_eval = self.last_checkpoint = self.start_time
        self._evaluate(self.wall_offset)  # the start row, as the local trainer's
        return self.stats()

    def stats(self) -> dict[str, Any]:
        """Counters of this run and of the whole job."""
        with self.lock:
            return {
                "elapsed_seconds": time.monotonic() - self.start_time if self.start_time else 0.0,
                "wall_seconds": self._wall(),
                "updates": self.server.updates,
                "env_steps": self.server.env_steps,
                "episodes": self.server.episodes,
                "run_updates": self.server.updates - self.start_updates,
                "run_env_steps": self.server.env_steps - self.start_steps,
                "updates_by_worker": dict(self.updates_by_worker),
                "incarnations": dict(self.incarnations),
                "last_loss": dict(self.last_loss),
                "last_eval": dict(self.rows[-1]) if self.rows else None,
                "stopped": self.stopped,
            }

    def tick(self) -> dict[str, Any]:
        """Evaluates and checkpoints when due (the trainer's intervals); returns stats."""
        now = time.monotonic()
        if now - self.last_eval >= self.spec["eval_interval"]:
            self._evaluate()
            self.last_eval = time.monotonic()
        if now - self.last_checkpoint >= self.spec["checkpoint_seconds"]:
            self._save()
            self.last_checkpoint = time.monotonic()
        return self.stats()

    def stop(self) -> None:
        """Workers stop at their next pull or push."""
        self.stopped = True

    def finish(self) -> dict[str, Any]:
        """Stops, writes the final curve row and checkpoint; returns stats and parameters."""
        self.stopped = True
        self.end_wall = self._wall()
        self._evaluate()
        self._save()
        result = self.stats()
        result["params"] = self.server.params()
        result["rows"] = list(self.rows)
        return result


class WorkerActor:
    """A Ray actor running one C++ GradientWorker: pull, rollout, push, in a loop.

    Each push returns the parameters after its update, so an update costs one round trip
    to the server: the gradient goes up, the fresh parameters come back.
    """

    def __init__(self, spec: dict[str, Any], index: int) -> None:
        """Registers with the server (which numbers this incarnation) and builds the units.

        The server is found by its name (``spec["server_name"]``): an actor handle among
        the constructor arguments would live in the object store, which Ray cannot
        guarantee for restarts.
        """
        import ray

        self.index = index
        server = ray.get_actor(spec["server_name"])
        self.server = server
        self.incarnation, start_updates = ray.get(server.register.remote(index))
        self.seed = worker_seed(spec["seed"], index, self.incarnation, start_updates)
        config = _rebuild_config(spec["env"], spec["task"], spec.get("dataset"))
        rollout = {k: spec["rollout"][k] for k in _ROLLOUT_OPTIONS}
        self.worker = _core.GradientWorker(
            config, index=index, seed=self.seed, units_per_thread=spec["units"], **rollout
        )
        self.rollouts = 0

    def run(self) -> dict[str, Any]:
        """Rolls out until the server says stop; returns this incarnation's counts.

        ``rollout_seconds`` is the time in C++ rollouts, ``sync_seconds`` the time waiting
        for pulls and pushes (Ray's transfer and the server's Adam step).
        """
        import ray

        rollout_seconds = sync_seconds = 0.0
        t0 = time.perf_counter()
        params = ray.get(self.server.pull.remote())
        sync_seconds += time.perf_counter() - t0
        while params is not None:
            t1 = time.perf_counter()
            self.worker.set_params(params)
            grad, agent_steps, episodes, loss = self.worker.rollout()
            t2 = time.perf_counter()
            rollout_seconds += t2 - t1
            self.rollouts += 1
            # The push returns the parameters after this update: the next rollout's pull.
            params = ray.get(self.server.push.remote(self.index, grad, agent_steps, episodes, loss))
            sync_seconds += time.perf_counter() - t2
        return {
            "index": self.index,
            "incarnation": self.incarnation,
            "rollouts": self.rollouts,
            "rollout_seconds": rollout_seconds,
            "sync_seconds": sync_seconds,
        }


class DistributedTrainer(RunFiles):
    """MR-A3C with a Ray parameter server and Ray worker actors; ``train()`` -> Policy.

    Args:
        address: the Ray cluster (``None``: the current Ray session, or a new local
            instance; ``"auto"``: the cluster this machine belongs to; ``"ray://host:10001"``:
            Ray Client).
        workers: worker actors, each with ``units`` basic units (environments of
            ``robots`` robots) batched in one forward per step.
        task, robots, minutes / agent_steps, out, resume, eval_interval, eval_episodes,
            checkpoint_minutes, seed, progress, preset, **options: as :class:`deepig.Trainer`
            (but no ``threads``: one worker is one process).
        worker_cpus: CPUs Ray reserves per worker (the server reserves none).
        max_restarts: how often Ray restarts one worker actor before the driver replaces
            it with a new one (at most ``max_replacements`` replacements in all).
    """

    def __init__(
        self,
        address: Optional[str] = None,
        workers: int = 2,
        task: str = "boxes",
        robots: int = 1,
        units: int = 8,
        minutes: Optional[float] = None,
        agent_steps: Optional[int] = None,
        out: Union[str, Path, None] = None,
        resume: Union[str, Path, None] = None,
        eval_interval: float = 10.0,
        eval_episodes: int = 20,
        checkpoint_minutes: float = 5.0,
        seed: int = 0,
        progress: Union[bool, Callable[[dict], Any]] = True,
        worker_cpus: float = 1.0,
        max_restarts: int = 3,
        max_replacements: Optional[int] = None,
        preset: Optional[str] = None,
        **options: Any,
    ) -> None:
        """See the class docstring."""
        a = check_run_arguments(
            minutes=minutes,
            agent_steps=agent_steps,
            robots=robots,
            units=units,
            seed=seed,
            eval_interval=eval_interval,
            eval_episodes=eval_episodes,
            checkpoint_minutes=checkpoint_minutes,
            task=task,
            out=out,
            resume=resume,
            progress=progress,
        )
        minutes, agent_steps, robots, units = (
            a["minutes"],
            a["agent_steps"],
            a["robots"],
            a["units"],
        )
        seed, eval_interval, eval_episodes = a["seed"], a["eval_interval"], a["eval_episodes"]
        checkpoint_minutes = a["checkpoint_minutes"]
        workers = check_int("workers", workers, 1, MAX_WORKERS)
        worker_cpus = check_float("worker_cpus", worker_cpus, 0.0, 1024.0)
        max_restarts = check_int("max_restarts", max_restarts, -1, 2**31 - 1)
        if max_replacements is not None:
            max_replacements = check_int("max_replacements", max_replacements, 0, 2**31 - 1)
        if address is not None and not isinstance(address, str):
            raise TypeError(
                f"address must be None, 'auto', 'local' or 'ray://HOST:PORT', got "
                f"{type(address).__name__} ({address!r})"
            )
        preset, options = run_options(preset, resume, options, task)
        several = {k for k in ("epochs", "clip_ratio", "normalize_advantage") if k in options}
        if several and (options.get("epochs", 1) != 1 or options.get("normalize_advantage")):
            raise ValueError(
                f"{', '.join(sorted(several))}: several epochs per rollout and advantage "
                "normalisation are options of the local trainer only (deepig.Trainer)"
            )
        for k in several:
            options.pop(k)
        # The shield's options are accepted only at their defaults (shield off).
        for key in ("shield", "shield_rule", "shield_penalty"):
            if key in options and check_option(key, options.pop(key)) != EXTRA_OPTIONS[key]:
                raise ValueError(
                    f"{key}: the collision shield is an option of the local trainer only "
                    "(deepig.Trainer)"
                )
        for key in ("avoidance_coef", "avoidance_rule"):
            if key in options and check_option(key, options.pop(key)) != EXTRA_OPTIONS[key]:
                raise ValueError(
                    f"{key}: learned avoidance is an option of the local trainer only "
                    "(deepig.Trainer)"
                )
        for key in ("lr_schedule", "lr_final"):
            if key in options and check_option(key, options.pop(key)) != EXTRA_OPTIONS[key]:
                raise ValueError(
                    f"{key}: the learning-rate schedule is an option of the local trainer "
                    "only (deepig.Trainer); the parameter server's Adam keeps lr constant"
                )
        for key in ("imitation_coef", "imitation_teacher", "teacher_value_coef", "teacher_samples"):
            if key in options and check_option(key, options.pop(key)) != EXTRA_OPTIONS[key]:
                raise ValueError(
                    f"{key}: teacher-guided training is an option of the local trainer only "
                    "(deepig.Trainer); preset='teacher' turns it on, so pass another preset "
                    "(or imitation_coef=0) here"
                )
        for key, what in (("hidden", "an LSTM of {} units"), ("channels", "{} filters")):
            if key not in options:
                continue
            size = check_option(key, options.pop(key))
            if size != EXTRA_OPTIONS[key]:
                raise ValueError(
                    f"{key}: this run's network has {what.format(size)} (the caller's or the "
                    f"resumed checkpoint's); the Ray trainer trains the paper's "
                    f"{EXTRA_OPTIONS[key]} only, other sizes train with deepig.Trainer"
                )
        unsupported = {"threads", "units_per_thread", "eval_greedy"} & set(options)
        if unsupported:
            raise ValueError(
                f"{', '.join(sorted(unsupported))}: not options of the distributed trainer "
                "(a worker is one process: use workers= and units=)"
            )
        hyper = {k: check_option(k, options.pop(k)) for k in list(options) if k in TABLE_I}
        table = {**TABLE_I, **hyper}
        self.env_config = make_config(**{**task_fields(task), **options}, num_robots=robots)
        # Fail here, in the driver, on options or a checkpoint that every actor would
        # fail on (the server runs on the driver's node, so it reads the same path).
        _core.GradientWorker(
            self.env_config, units_per_thread=units, **{k: table[k] for k in _ROLLOUT_OPTIONS}
        )
        probe = _core.ParameterServer(
            self.env_config.obs_height,
            self.env_config.obs_width,
            **{k: table[k] for k in _ADAM_OPTIONS},
        )
        if resume is not None:
            if not Path(resume).is_file():
                raise ValueError(f"resume: no checkpoint at {str(resume)!r}")
            try:
                probe.resume(str(resume))
            except ValueError as e:
                raise ValueError(f"resume: {e}") from None
        self.address = address
        self.num_workers = workers
        self.out = Path(out) if out is not None else None
        self.resume = str(resume) if resume is not None else None
        self.minutes = float(minutes) if minutes is not None else None
        self.agent_steps = int(agent_steps) if agent_steps is not None else None
        self.worker_cpus = float(worker_cpus)
        self.max_restarts = max_restarts
        self.max_replacements = 3 * workers if max_replacements is None else max_replacements
        env = config_dict(self.env_config)
        self.metadata = run_metadata(
            preset,
            task,
            robots,
            self.env_config,
            {
                **table,
                "units_per_thread": units,
                "threads": workers,
                "seed": seed,
                "max_seconds": self.minutes * 60 if self.minutes else 0.0,
                "max_agent_steps": self.agent_steps or 0,
                "eval_interval_seconds": float(eval_interval),
                "eval_episodes": eval_episodes,
                "checkpoint_interval_seconds": float(checkpoint_minutes) * 60,
            },
            distributed={"address": address, "workers": workers},
        )
        dataset = self.metadata.get("dataset")
        self.spec: dict[str, Any] = {
            "task": task,
            "env": env,
            "dataset": self.env_config.dataset if dataset is not None else None,
            "units": units,
            "seed": seed,
            "rollout": {k: table[k] for k in _ROLLOUT_OPTIONS},
            "adam": {k: table[k] for k in _ADAM_OPTIONS},
            "eval_interval": float(eval_interval),
            "eval_episodes": eval_episodes,
            "checkpoint_seconds": float(checkpoint_minutes) * 60,
            "metadata": json.dumps(self.metadata),
            "out": str(self.out.resolve()) if self.out is not None else None,
            "server_name": f"deepig-parameter-server-{uuid.uuid4().hex[:12]}",
        }
        self._progress = progress_callback(progress)
        self.server: Any = None
        self.workers: list[Any] = []
        self.rows: list[dict[str, Any]] = []
        self.stats: dict[str, Any] = {}
        self.worker_failures = 0
        #: What each worker's last incarnation returned (rollouts, rollout/sync seconds).
        self.worker_results: list[dict[str, Any]] = []

    @property
    def updates(self) -> int:
        """Shared-Adam updates so far (all runs), as of the last poll."""
        return int(self.stats.get("updates", 0))

    @property
    def agent_steps_done(self) -> int:
        """Agent-steps of training so far (all runs), as of the last poll."""
        return int(self.stats.get("env_steps", 0))

    def _new_worker(self, ray: Any, index: int) -> tuple[Any, Any]:
        actor_cls = ray.remote(
            num_cpus=self.worker_cpus,
            max_restarts=self.max_restarts,
            max_task_retries=-1,
            scheduling_strategy="SPREAD",
        )(WorkerActor)
        actor = actor_cls.remote(self.spec, index)
        return actor, actor.run.remote()

    def _server_options(self, ray: Any) -> dict[str, Any]:
        options: dict[str, Any] = dict(
            name=self.spec["server_name"],
            num_cpus=0,
            max_concurrency=16,
            max_restarts=2,
            max_task_retries=-1,
        )
        if self.out is not None:
            # The checkpoint and the curve are files: keep the server on the driver's node.
            from ray.util.scheduling_strategies import NodeAffinitySchedulingStrategy

            try:
                node = ray.get_runtime_context().get_node_id()
                options["scheduling_strategy"] = NodeAffinitySchedulingStrategy(node, soft=True)
            except Exception:  # noqa: BLE001 - Ray Client has no local node
                pass
        return options

    def train(self) -> Policy:
        """Trains for the budget; returns the policy.

        Ctrl-C, or an exception in the progress callback, stops the workers, writes the
        final curve row and checkpoint, and is re-raised. The actors are killed at the end
        (also after an error); a Ray instance started here is shut down.
        """
        if self.out is None:
            return self._train()
        make_out_dir(self.out)
        with out_lock(self.out):  # one trainer per out directory, as the local trainer
            return self._train()

    def _train(self) -> Policy:
        ray = _require_ray()
        started_ray = not ray.is_initialized()
        if started_ray:
            ray.init(address=self.address, include_dashboard=False, log_to_driver=True)
        if self.out is not None:
            (self.out / "config.json").write_text(json.dumps(self.metadata, indent=2))
        self.server, self.workers = None, []
        error: Optional[BaseException] = None
        try:
            cpus = float(ray.cluster_resources().get("CPU", 0))
            if cpus < self.num_workers * self.worker_cpus:
                warnings.warn(
                    f"the Ray cluster has {cpus:g} CPUs; {self.num_workers} workers x "
                    f"{self.worker_cpus:g} CPUs will not all be scheduled",
                    stacklevel=2,
                )
            server_cls = ray.remote(**self._server_options(ray))(ParameterServerActor)
            self.server = server_cls.remote(self.spec, self.resume)
            self.stats = ray.get(self.server.start.remote())
            runs = []
            for i in range(self.num_workers):
                actor, ref = self._new_worker(ray, i)
                self.workers.append(actor)
                runs.append(ref)
            try:
                self._drive(ray, runs)
            except BaseException as e:  # Ctrl-C, a failing progress callback: save, re-raise
                error = e
            ray.get(self.server.stop.remote())
            done, pending = ray.wait(runs, num_returns=len(runs), timeout=60.0)
            self.worker_results = []
            for ref in done:
                try:
                    self.worker_results.append(ray.get(ref))
                except ray.exceptions.RayActorError:
                    pass  # it died while stopping; nothing of its work is lost
            result = ray.get(self.server.finish.remote())
            self.stats = {k: v for k, v in result.items() if k not in ("params", "rows")}
            self.rows = result["rows"]
            params = result["params"]
        finally:
            # Also after an error: actors left behind would hold the session's CPUs.
            for actor in [*self.workers, self.server]:
                if actor is not None:
                    try:
                        ray.kill(actor, no_restart=True)
                    except Exception:  # noqa: BLE001 - already gone
                        pass
            if started_ray:
                ray.shutdown()
        if self.out is not None:
            (self.out / "config.json").write_text(json.dumps(self.metadata, indent=2))
            if self.curve_path.exists():
                plot_run_curve(
                    self.curve_path,
                    f"DeepIG N={self.metadata['robots']}, {self.num_workers} Ray workers",
                    f"MR-A3C on Ray, {self.metadata['task']}",
                    stacklevel=4,  # train -> _train -> plot_run_curve
                )
        if error is not None:
            raise error
        env = self.env_config
        metadata = {**self.metadata, "updates": self.updates, "env_steps": self.agent_steps_done}
        return Policy(params, env.obs_height, env.obs_width, metadata)

    def _drive(self, ray: Any, runs: list[Any]) -> None:
        """Polls the server until the budget is spent; replaces workers that are gone."""
        start = time.monotonic()
        seen_incarnations: dict[int, int] = {}
        while True:
            time.sleep(0.25)
            self.stats = ray.get(self.server.tick.remote())
            elapsed = time.monotonic() - start
            steps = self.stats["run_env_steps"]
            fraction = 0.0
            if self.minutes is not None:
                fraction = max(fraction, elapsed / (self.minutes * 60))
            if self.agent_steps is not None:
                fraction = max(fraction, steps / self.agent_steps)
            for index, n in self.stats["incarnations"].items():
                if n > seen_incarnations.get(index, 1) and index in seen_incarnations:
                    print(f"worker {index} restarted (incarnation {n - 1})", file=sys.stderr)
                seen_incarnations[index] = n
            self._replace_dead_workers(ray, runs)
            if self._progress is not None:
                p = {
                    "elapsed_seconds": elapsed,
                    "budget_fraction": min(fraction, 1.0),
                    "env_steps": self.stats["env_steps"],
                    "updates": self.stats["updates"],
                    "episodes": self.stats["episodes"],
                    "steps_per_second": steps / elapsed if elapsed > 0 else 0.0,
                    "last_eval": self.stats["last_eval"],
                    "updates_by_worker": self.stats["updates_by_worker"],
                    "incarnations": self.stats["incarnations"],
                }
                keep = self._progress(p)
                if keep is not None and not keep:
                    return
            if fraction >= 1.0:
                return

    def _replace_dead_workers(self, ray: Any, runs: list[Any]) -> None:
        """A worker loop that ended before the stop died for good: start a new worker."""
        done, _ = ray.wait(runs, num_returns=len(runs), timeout=0)
        for ref in done:
            i = runs.index(ref)
            try:
                ray.get(ref)
                error: Optional[BaseException] = None
            except ray.exceptions.RayActorError as e:
                error = e
            # Any other exception (a bug, bad input) propagates from ray.get above.
            self.worker_failures += 1
            if self.worker_failures > self.max_replacements:
                raise RuntimeError(
                    f"worker {i} is gone and {self.max_replacements} replacements are used up"
                ) from error
            print(
                f"worker {i} is gone ({type(error).__name__ if error else 'its loop ended'}); "
                "starting a replacement",
                file=sys.stderr,
            )
            self.workers[i], runs[i] = self._new_worker(ray, i)


def train(**kwargs: Any) -> Policy:
    """``DistributedTrainer(**kwargs).train()``: MR-A3C on a Ray cluster."""
    return DistributedTrainer(**kwargs).train()

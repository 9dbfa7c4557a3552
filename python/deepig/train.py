"""Training DeepIG agents with the C++ MR-A3C trainer (paper Sec. IV-D, Table I)."""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import sys
import time
import warnings
from pathlib import Path
from typing import Any, Callable, Iterator, Optional, Union

from deepig import _core
from deepig._checks import check_bool, check_float, check_int, check_seed
from deepig.config import config_dict, make_config
from deepig.curves import plot_run_curve
from deepig.datasets import dataset_record, task_fields
from deepig.policy import (
    MAX_CHANNELS,
    MAX_HIDDEN,
    Policy,
    check_choice,
    check_shield_rule,
    trained_env,
)
from deepig.tensorboard import TensorBoardLogger

#: The C++ trainer's defaults (``TrainerConfig::Fields()``, where each is written once).
_CORE_DEFAULTS: dict[str, Any] = _core.trainer_defaults()

#: Table I of the paper (and the spec's MR-A3C section), from the C++ defaults.
TABLE_I: dict[str, Any] = {
    k: _CORE_DEFAULTS[k]
    for k in (
        "lr",
        "beta1",
        "beta2",
        "eps",
        "gamma",
        "gae_lambda",
        "value_coef",
        "entropy_coef",
        "max_grad_norm",
        "tmax",
        "reward_scale",
    )
}

#: Named starting points for training (docs/training.md, "Presets"): ``paper`` is exactly
#: Table I with the paper's observation and reward; ``tuned`` is the learning study's best
#: from the reward alone (RESULTS.md, "Learning study"); ``teacher`` is ``tuned`` with the
#: oracle as a teacher (``imitation_coef=1``), the recipe of the shipped ``boxes-n1``.
#: Explicit options override a preset's values.
PRESETS: dict[str, dict[str, Any]] = {
    "paper": {**TABLE_I, "view": "global", "coverage_bonus": 0.0},
    "tuned": {
        **TABLE_I,
        "view": "egocentric",
        "gamma": 0.95,
        "gae_lambda": 0.95,
        "entropy_coef": 0.001,
        "coverage_bonus": 0.01,
    },
}
PRESETS["teacher"] = {**PRESETS["tuned"], "imitation_coef": 1.0, "imitation_teacher": "oracle"}
#: The preset that ``deepig.Trainer`` and ``deepig train`` use unless told otherwise.
DEFAULT_PRESET = "tuned"

#: Options beside Table I: the learning rate's schedule and where it ends, several epochs
#: per rollout (a PPO-style update, 1 = A3C), advantage normalisation, the collision
#: shield, the reward for the moves it replaces, its rule, the learned-avoidance term, the
#: teacher-guided terms (the teacher's move, its move values), the teacher and the fields
#: the posterior teacher draws per decision, and the LSTM's size (docs/training.md).
EXTRA_OPTIONS: dict[str, Any] = {
    k: _CORE_DEFAULTS[k]
    for k in (
        "lr_schedule",
        "lr_final",
        "epochs",
        "clip_ratio",
        "normalize_advantage",
        "shield",
        "shield_penalty",
        "shield_rule",
        "avoidance_coef",
        "avoidance_rule",
        "imitation_coef",
        "imitation_teacher",
        "teacher_value_coef",
        "teacher_samples",
        "hidden",
        "channels",
    )
}

#: Which moves learned avoidance counts safe (docs/training.md, "Learned avoidance"):
#: those whose cell no other robot can reach this step, or those whose cell no other
#: robot moves to this step.
AVOIDANCE_RULES: tuple[str, ...] = tuple(_core.AVOIDANCE_RULES)

#: The planners teacher-guided training can imitate (docs/training.md, "Learning from a
#: teacher"): the oracle reads the true field; the others only what the robots measured.
#: The C++ trainer's list (``a3c::TeacherNames``), the default first.
IMITATION_TEACHERS: tuple[str, ...] = tuple(_core.IMITATION_TEACHERS)

#: How the learning rate moves over one training call (docs/training.md, "MR-A3C"):
#: constant (Table I), or from ``lr`` down to ``lr_final`` along a line or a half cosine
#: as the call's budget is spent. The C++ trainer's list (``a3c::LrScheduleNames``), the
#: default first.
LR_SCHEDULES: tuple[str, ...] = tuple(_core.LR_SCHEDULES)

#: The most fields the posterior teacher may draw per decision (``teacher_samples``).
MAX_TEACHER_SAMPLES: int = _core.MAX_TEACHER_SAMPLES

_TRAINER_OPTIONS = set(TABLE_I) | set(EXTRA_OPTIONS) | {"units_per_thread", "eval_greedy"}


_OPTION_DEFAULTS: dict[str, Any] = {k: _CORE_DEFAULTS[k] for k in _TRAINER_OPTIONS}


def check_option(key: str, value: Any) -> Any:
    """A trainer option of the right kind (the C++ trainer checks the ranges): a TypeError
    or ValueError naming it instead of pybind11's "Unable to cast"."""
    default = _OPTION_DEFAULTS[key]
    if key == "shield_rule":
        return check_shield_rule(value)
    if key == "avoidance_rule":
        return check_choice(key, value, AVOIDANCE_RULES)
    if key == "imitation_teacher":
        return check_choice(key, value, IMITATION_TEACHERS)
    if key == "lr_schedule":
        return check_choice(key, value, LR_SCHEDULES)
    if key == "hidden":
        return check_int(key, value, 1, MAX_HIDDEN)
    if key == "channels":
        return check_int(key, value, 1, MAX_CHANNELS)
    if key == "teacher_samples":
        return check_int(key, value, 1, MAX_TEACHER_SAMPLES)
    if isinstance(default, bool):
        return check_bool(key, value)
    if isinstance(default, int):
        return check_int(key, value, -(2**31), 2**31 - 1)
    return check_float(key, value)


#: Limits of the trainers' arguments (docs/semantics.md, "Valid ranges").
MAX_THREADS = 256
MAX_UNITS = 4096
MAX_ROBOTS = 2**31 - 1
MAX_EVAL_EPISODES = 100_000
MAX_MINUTES = 1e7


def check_run_arguments(
    *,
    minutes: Any,
    agent_steps: Any,
    robots: Any,
    units: Any,
    seed: Any,
    eval_interval: Any,
    eval_episodes: Any,
    checkpoint_minutes: Any,
    task: Any,
    out: Any,
    resume: Any,
    progress: Any,
) -> dict[str, Any]:
    """The arguments :class:`Trainer` and :class:`deepig.distributed.DistributedTrainer`
    share, checked once for both: a TypeError/ValueError naming the argument and its
    range, before anything is built. Returns them normalised (ints, floats)."""
    if minutes is None and agent_steps is None:
        raise ValueError("give a budget: minutes=... and/or agent_steps=...")
    if not (progress is True or progress is False or callable(progress)):
        raise TypeError(
            f"progress must be True, False or a callable taking the progress dict, got "
            f"{type(progress).__name__} ({progress!r})"
        )
    if not isinstance(task, str):
        raise TypeError(f"task must be a str, got {type(task).__name__}")
    if out is not None and not isinstance(out, (str, Path)):
        raise TypeError(f"out must be a str or Path, got {type(out).__name__}")
    if resume is not None and not isinstance(resume, (str, Path)):
        raise TypeError(f"resume must be a str or Path, got {type(resume).__name__}")
    return dict(
        minutes=None
        if minutes is None
        else check_float("minutes", minutes, 0.0, MAX_MINUTES, lo_open=True),
        agent_steps=None
        if agent_steps is None
        else check_int("agent_steps", agent_steps, 1, 2**62),
        robots=check_int("robots", robots, 1, MAX_ROBOTS),
        units=check_int("units", units, 1, MAX_UNITS),
        seed=check_seed("seed", seed),
        eval_interval=check_float("eval_interval", eval_interval, 0.0, 1e9, lo_open=True),
        eval_episodes=check_int("eval_episodes", eval_episodes, 0, MAX_EVAL_EPISODES),
        checkpoint_minutes=check_float(
            "checkpoint_minutes", checkpoint_minutes, 0.0, 1e9, lo_open=True
        ),
    )


def make_out_dir(out: Path) -> None:
    """Creates a run's output directory; ValueError naming ``out`` when it cannot be."""
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise ValueError(f"out: cannot create the output directory {str(out)!r}: {e}") from None
    probe = out / ".deepig-write-test"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise ValueError(f"out: cannot write into {str(out)!r}: {e}") from None


@contextlib.contextmanager
def out_lock(out: Path) -> Iterator[None]:
    """Holds ``out/.deepig-train.lock`` (an exclusive flock) while a trainer writes there:
    a second trainer on the same directory is refused instead of interleaving its
    checkpoints and curve with the first's. The lock goes with the process, however it
    ends (a SIGKILL included), so a killed run never blocks its ``--resume``."""
    path = out / ".deepig-train.lock"
    f = open(path, "a+")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        f.seek(0)
        holder = f.read().strip() or "another process"
        f.close()
        raise ValueError(
            f"out: {str(out)!r} is in use by another trainer ({holder}); give each run its "
            "own out directory, or wait for that one to finish"
        ) from None
    try:
        f.seek(0)
        f.truncate()
        f.write(f"pid {os.getpid()}")
        f.flush()
        yield
    finally:
        fcntl.flock(f, fcntl.LOCK_UN)
        f.close()


def checkpoint_metadata(path: Union[str, Path]) -> tuple[dict[str, Any], dict[str, int]]:
    """The JSON metadata of a checkpoint (``{}`` if it has none) and its network's size
    (``{"hidden": LSTM units, "channels": convolution filters}``); ``ValueError`` if there
    is no checkpoint at ``path``."""
    if not Path(path).is_file():
        raise ValueError(f"resume: no checkpoint at {str(path)!r}")
    ck = _core.load_checkpoint(str(path))
    text = ck["metadata"]
    size = {"hidden": int(ck["hidden"]), "channels": int(ck["channels"])}
    try:
        meta = json.loads(text) if text else {}
    except (ValueError, TypeError):  # not JSON, or not UTF-8 (bytes)
        return {}, size
    return (meta if isinstance(meta, dict) else {}), size


def resolve_preset(
    preset: Optional[str], trained: Optional[dict[str, Any]], options: dict[str, Any]
) -> str:
    """The preset a run uses: the caller's; else, when resuming (``trained``: the
    checkpoint's metadata), the checkpoint's (``paper`` for checkpoints from before
    presets existed); else :data:`DEFAULT_PRESET`."""
    if preset is not None:
        if not isinstance(preset, str):
            raise TypeError(f"preset must be a str ({', '.join(PRESETS)}), got {preset!r}")
        preset_options(preset)  # validates the name
        return preset
    if trained is not None:
        return str(trained.get("preset", "paper"))
    return DEFAULT_PRESET


def check_view(
    options: dict[str, Any], explicit: dict[str, Any], task: str, checkpoint_env: Optional[dict]
) -> None:
    """Clear errors for the two ways a preset's view can surprise: a resumed checkpoint
    (``checkpoint_env``: its environment fields) trained in another view, and an egocentric
    canvas too large for the observation."""
    view = options.get("view", "global")
    if checkpoint_env is not None:
        trained = checkpoint_env.get("view", "global")
        if trained != view:
            raise ValueError(
                f"resume: the checkpoint was trained with view={trained!r}, this run would "
                f"use view={view!r}; pass view={trained!r} (or the preset it was trained with)"
            )
    if view == "egocentric" and "view" not in explicit:
        fields = {**task_fields(task), **explicit}
        rows, cols = int(fields.get("rows", 10)), int(fields.get("cols", 10))
        height, width = int(fields.get("obs_height", 42)), int(fields.get("obs_width", 42))
        if height < 2 * rows - 1 or width < 2 * cols - 1:
            raise ValueError(
                f"the preset's egocentric view needs obs_height >= 2 rows - 1 and obs_width >= "
                f"2 cols - 1 ({2 * rows - 1} x {2 * cols - 1} for a {rows} x {cols} grid, got "
                f"{height} x {width}): pass obs_height/obs_width, view='global' or "
                "preset='paper'"
            )


def run_options(
    preset: Optional[str], resume: Any, options: dict[str, Any], task: str
) -> tuple[str, dict[str, Any]]:
    """The preset a run uses and its options: the preset's, overridden by the caller's
    (both trainers)."""
    # The checkpoint is read once.
    trained, size = checkpoint_metadata(resume) if resume is not None else (None, None)
    env = trained_env(trained) if trained is not None else None
    preset = resolve_preset(preset, trained, options)
    merged = {**preset_options(preset), **options}
    what = {"hidden": "LSTM has {} units", "channels": "convolutions have {} filters"}
    for key, had in (size or {}).items():  # the network's size is the checkpoint's
        asked = check_option(key, merged[key]) if key in merged else had
        merged[key] = had
        if asked != had:
            raise ValueError(
                f"{key}: the checkpoint's {what[key].format(had)}, this run asks for {asked}; "
                "resume it at its own size, or widen it first (tools/widen_network.py)"
            )
    check_view(merged, options, task, env)
    if env is not None:
        carry_env_options(merged, options, env, task)
    was = trained.get("trainer") if trained is not None else None
    if isinstance(was, dict) and was.get("shield") is True and "shield" not in options:
        warnings.warn(
            "resume: the checkpoint was trained through the collision shield; this run "
            "trains without it (pass shield=True / --shield to keep it)",
            stacklevel=3,
        )
    paid = was.get("shield_penalty") if isinstance(was, dict) else None
    if isinstance(paid, (int, float)) and paid > 0 and "shield_penalty" not in options:
        warnings.warn(
            f"resume: the checkpoint was trained with shield_penalty={paid}; this run "
            "trains without it (pass shield_penalty= / --shield-penalty to keep it)",
            stacklevel=3,
        )
    taught = was.get("avoidance_coef") if isinstance(was, dict) else None
    if isinstance(taught, (int, float)) and taught > 0 and "avoidance_coef" not in options:
        warnings.warn(
            f"resume: the checkpoint was trained with avoidance_coef={taught} "
            f"(avoidance_rule={was.get('avoidance_rule', 'reachable')!r}); this run "
            "trains without it (pass avoidance_coef= / --avoidance-coef to keep it)",
            stacklevel=3,
        )
    taught_rule = was.get("avoidance_rule") if isinstance(was, dict) else None
    coef = merged.get("avoidance_coef", 0.0)
    if (
        taught_rule not in (None, "reachable")
        and isinstance(coef, (int, float))
        and coef > 0
        and "avoidance_rule" not in options
    ):
        warnings.warn(
            f"resume: the checkpoint was trained with avoidance_rule={taught_rule!r}; this "
            "run uses the reachable rule (pass avoidance_rule= / --avoidance-rule to keep it)",
            stacklevel=3,
        )
    rule = was.get("shield_rule") if isinstance(was, dict) else None
    if (
        rule not in (None, "intent")
        and merged.get("shield") is True
        and "shield_rule" not in options
    ):
        warnings.warn(
            f"resume: the checkpoint was trained with shield_rule={rule!r}; this run trains "
            "with the intent rule (pass shield_rule= / --shield-rule to keep it)",
            stacklevel=3,
        )
    schedule = was.get("lr_schedule") if isinstance(was, dict) else None
    if schedule not in (None, "constant") and "lr_schedule" not in options:
        warnings.warn(
            f"resume: the checkpoint was trained with lr_schedule={schedule!r} (from lr="
            f"{was.get('lr')} to lr_final={was.get('lr_final')}); this run trains at a "
            f"constant lr={merged.get('lr')} (pass lr_schedule= / --lr-schedule to schedule "
            "it again, or lr= the rate the run had reached: its curve's lr column)",
            stacklevel=3,
        )
    teacher = was.get("imitation_teacher") if isinstance(was, dict) else None
    imitation = merged.get("imitation_coef", 0.0)
    taught_by_teacher = isinstance(imitation, (int, float)) and imitation > 0
    value_coef = merged.get("teacher_value_coef", 0.0)
    taught_by_values = isinstance(value_coef, (int, float)) and value_coef > 0
    taught = taught_by_teacher or taught_by_values
    if teacher not in (None, "oracle") and taught and "imitation_teacher" not in options:
        warnings.warn(
            f"resume: the checkpoint was trained with imitation_teacher={teacher!r}; this "
            "run learns from the oracle (pass imitation_teacher= / --imitation-teacher to "
            "keep it)",
            stacklevel=3,
        )
    samples = was.get("teacher_samples") if isinstance(was, dict) else None
    default_samples = EXTRA_OPTIONS["teacher_samples"]
    if (
        samples not in (None, default_samples)
        and taught
        and merged.get("imitation_teacher") == "posterior"  # this run's teacher
        and "teacher_samples" not in options
    ):
        warnings.warn(
            f"resume: the checkpoint's posterior teacher drew teacher_samples={samples}; "
            f"this run's draws {default_samples} (pass teacher_samples= / --teacher-samples "
            "to keep it)",
            stacklevel=3,
        )
    if taught:  # the run's record names its teacher
        merged.setdefault("imitation_teacher", EXTRA_OPTIONS["imitation_teacher"])
        if merged["imitation_teacher"] == "posterior":  # and how many fields it drew
            merged.setdefault("teacher_samples", default_samples)
    if merged.get("imitation_teacher") != "posterior" and (
        merged.get("teacher_samples") == default_samples
    ):
        # The default count named beside another teacher draws nothing: not recorded.
        merged.pop("teacher_samples")
    return preset, merged


#: Environment options a resumed run takes from its checkpoint unless the caller names
#: them: what the network sees (other robots, the picture's source) and which reward it
#: was paid (docs/training.md, "Resuming"). The view is checked by :func:`check_view`
#: instead; the task's own fields (grid, generator) come from ``task``, so a run may
#: continue on another task. The estimator and its GP hyperparameters, and the trainer
#: options (gamma, lr, reward_scale, coverage_bonus, ...), come from the preset and the call.
RESUME_CARRIED = ("others", "render", "reward_mode", "auc_weighted_reward", "collision_penalty")


def carry_env_options(
    merged: dict[str, Any], explicit: dict[str, Any], trained: dict[str, Any], task: str
) -> None:
    """On resume, sets each of :data:`RESUME_CARRIED` that the caller did not name to the
    checkpoint's value (a note on stderr when that differs from what the task and preset
    would give), and warns when the caller names a value other than the checkpoint's
    (allowed: a deliberate change of picture or reward, as in RESULTS.md's study
    section 8)."""
    defaults = {**config_dict(_core.Config()), **task_fields(task)}
    for key in RESUME_CARRIED:
        was = trained.get(key)
        if was is None:  # not recorded (older checkpoints) or malformed: nothing to carry
            continue
        if key in explicit:
            if explicit[key] != was:
                warnings.warn(
                    f"resume: the checkpoint was trained with {key}={was!r}, this run uses "
                    f"{key}={explicit[key]!r}",
                    stacklevel=4,  # the caller of Trainer(...) / DistributedTrainer(...)
                )
            continue
        if merged.get(key, defaults.get(key)) != was:
            print(f"resume: {key}={was!r} as the checkpoint was trained", file=sys.stderr)
        merged[key] = was


def run_metadata(
    preset: str, task: str, robots: int, env_config: Any, trainer: dict[str, Any], **extra: Any
) -> dict[str, Any]:
    """A run's metadata (checkpoints, ``config.json``, shipped agents): the preset, the
    task, the environment and the trainer options, the rasters of a dataset task."""
    metadata = {
        "preset": preset,
        "task": task,
        "robots": robots,
        "env": config_dict(env_config),
        "trainer": dict(trainer),
        **extra,
    }
    dataset = dataset_record(env_config, task)
    if dataset is not None:
        metadata["dataset"] = dataset
    return metadata


def progress_callback(progress: Any) -> Any:
    """The ``progress`` argument of both trainers as a callback (or None)."""
    if progress is True:
        return ProgressPrinter()
    return None if progress is False else progress


class RunFiles:
    """The files of a run inside ``out`` (both trainers)."""

    out: Optional[Path]

    @property
    def checkpoint_path(self) -> Path:
        """Where the checkpoint goes (inside ``out``)."""
        assert self.out is not None
        return self.out / "checkpoint.ckpt"

    @property
    def curve_path(self) -> Path:
        """The learning-curve CSV (inside ``out``)."""
        assert self.out is not None
        return self.out / "learning_curve.csv"


def preset_options(preset: str) -> dict[str, Any]:
    """A copy of a preset's options (``ValueError`` naming the valid presets)."""
    if preset not in PRESETS:
        raise ValueError(f"preset must be one of {', '.join(PRESETS)}; got {preset!r}")
    return dict(PRESETS[preset])


def _format_seconds(s: float) -> str:
    s = max(0, int(round(s)))
    return f"{s // 3600}h{s % 3600 // 60:02d}m" if s >= 3600 else f"{s // 60}m{s % 60:02d}s"


class ProgressPrinter:
    """Prints a progress line with ETA every ``every`` seconds."""

    def __init__(self, every: float = 5.0, stream: Any = None) -> None:
        """``stream`` defaults to stderr."""
        self.every = every
        self.stream = stream or sys.stderr
        self._last = -1e9

    def __call__(self, p: dict[str, Any]) -> bool:
        """The trainer's progress callback."""
        now = time.monotonic()
        if now - self._last < self.every:
            return True
        self._last = now
        frac = p["budget_fraction"]
        eta = p["elapsed_seconds"] * (1 - frac) / frac if frac > 0 else float("nan")
        ev = p["last_eval"]
        lr = f" | lr {p['lr']:.3g}" if p.get("lr") else ""  # the local trainer's rate now
        print(
            f"[{100 * frac:5.1f}%] {_format_seconds(p['elapsed_seconds'])} elapsed, "
            f"{_format_seconds(eta) if eta == eta else '?'} left | "
            f"{p['env_steps']:,} agent-steps ({p['steps_per_second']:,.0f}/s) | "
            f"{p['updates']:,} updates | eval AUC {ev['mean_auc']:.1f} ± {ev['std_auc']:.1f}, "
            f"collisions {100 * ev['collision_rate']:.0f}%{lr}",
            file=self.stream,
            flush=True,
        )
        return True


class Trainer(RunFiles):
    """MR-A3C on a DeepIG task; ``train()`` returns the trained :class:`Policy`.

    Args:
        task: a task of :data:`deepig.datasets.TASKS` (``boxes``, ``gaussian``, ``gp``,
            ``terrain``, or one of :func:`deepig.datasets.register_task`; the metadata
            then records the rasters, :func:`deepig.datasets.dataset_record`).
        robots: robots per environment (N).
        threads: worker threads; units: basic units (environments) per thread.
        minutes / agent_steps: the budget of one ``train()`` call (either or both).
        out: a directory for ``checkpoint.ckpt``, ``learning_curve.csv``,
            ``learning_curve.png`` and ``config.json`` (optional).
        resume: a checkpoint to continue from (network, optimiser, counters); its
            ``others``, ``render``, ``reward_mode``, ``auc_weighted_reward`` and
            ``collision_penalty`` carry over
            unless named here (:data:`RESUME_CARRIED`, docs/training.md, "Resuming").
        eval_interval: seconds between learning-curve evaluations; eval_episodes: how many
            held-out seeded episodes each uses.
        seed: network initialisation and exploration seed.
        progress: print progress lines (or pass a callable taking the progress dict).
        tensorboard: a directory for TensorBoard logs of every learning-curve row
            (:mod:`deepig.tensorboard`; needs tensorboardX).
        preset: ``"tuned"`` (the learning study's best from the reward alone),
            ``"teacher"`` (``tuned`` with the oracle as a teacher) or ``"paper"`` (Table I
            and the paper's observation); see :data:`PRESETS`. Default: the checkpoint's preset
            when resuming (``"paper"`` for older checkpoints), else ``"tuned"``.
        **options: Table I hyperparameters (:data:`TABLE_I` names), the options of
            :data:`EXTRA_OPTIONS` (``lr_schedule``: ``"constant"``, ``"linear"`` or
            ``"cosine"``, the rate over the call's budget from ``lr`` to ``lr_final``,
            :data:`LR_SCHEDULES`; ``epochs``, ``clip_ratio``, ``normalize_advantage``,
            ``shield``: training through the collision shield, ``shield_penalty``: the
            reward -shield_penalty for a sampled move the shield replaced, ``shield_rule``:
            its rule, ``"intent"`` or ``"positions"``, ``avoidance_coef``: the weight of
            the learned-avoidance term, -log P(safe move), ``avoidance_rule``: which moves
            are safe, ``"reachable"`` or ``"moves"``, ``hidden``: the LSTM's size, 1 to
            1024, default 256, the paper's, a resumed run's the checkpoint's; ``channels``:
            the filters of each convolution, 1 to 256, default 32, the paper's, likewise;
            docs/training.md) and
            environment config fields (``rows``, ``reward_mode``, ``noise_std``, ``view``,
            ...); they override the preset's.
    """

    def __init__(
        self,
        task: str = "boxes",
        robots: int = 1,
        threads: int = 2,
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
        tensorboard: Union[str, Path, None] = None,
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
        threads = check_int("threads", threads, 1, MAX_THREADS)
        if tensorboard is not None and not isinstance(tensorboard, (str, Path)):
            raise TypeError(f"tensorboard must be a str or Path, got {type(tensorboard).__name__}")
        preset, options = run_options(preset, resume, options, task)
        env_kwargs = {k: v for k, v in options.items() if k not in _TRAINER_OPTIONS}
        hyper = {k: check_option(k, v) for k, v in options.items() if k in _TRAINER_OPTIONS}
        # The task's fields, overridden by the caller's (e.g. generator="dataset").
        self.env_config = make_config(**{**task_fields(task), **env_kwargs}, num_robots=robots)
        self.out = Path(out) if out is not None else None
        trainer_options: dict[str, Any] = dict(hyper)
        if "units_per_thread" not in hyper:
            trainer_options["units_per_thread"] = units
        trainer_options.update(
            threads=threads,
            seed=seed,
            max_seconds=float(minutes) * 60 if minutes is not None else 0.0,
            max_agent_steps=int(agent_steps) if agent_steps is not None else 0,
            eval_interval_seconds=float(eval_interval),
            eval_episodes=eval_episodes,
            checkpoint_interval_seconds=float(checkpoint_minutes) * 60,
        )
        self.metadata = run_metadata(preset, task, robots, self.env_config, trainer_options)
        if self.out is not None:
            make_out_dir(self.out)
            trainer_options["curve_path"] = str(self.curve_path)
            trainer_options["checkpoint_path"] = str(self.checkpoint_path)
        trainer_options["metadata"] = json.dumps(self.metadata)
        self._trainer = _core.Trainer(self.env_config, trainer_options)
        if resume is not None:
            self._trainer.resume(str(resume))
        self._progress = progress_callback(progress)
        self.rows: list[dict[str, Any]] = []
        self.tensorboard = None
        if tensorboard is not None:
            self.tensorboard = TensorBoardLogger(tensorboard)

    def train(self) -> Policy:
        """Trains for the budget (Ctrl-C stops cleanly and saves); returns the policy."""
        progress = self._progress
        if self.tensorboard is not None:
            logger, user = self.tensorboard, self._progress

            def progress(p: dict[str, Any]) -> Any:
                logger.progress(p)
                return user(p) if user is not None else True

        lock = out_lock(self.out) if self.out is not None else contextlib.nullcontext()
        with lock:
            return self._train_locked(progress)

    def _train_locked(self, progress: Any) -> Policy:
        try:
            self.rows += self._trainer.train(progress)
        finally:
            if self.tensorboard is not None:
                for row in self.rows:
                    self.tensorboard.log_row(row)
                self.tensorboard.flush()
            if self.out is not None:
                (self.out / "config.json").write_text(json.dumps(self.metadata, indent=2))
                if self.curve_path.exists():
                    plot_run_curve(
                        self.curve_path,
                        f"DeepIG N={self.metadata['robots']}",
                        f"MR-A3C on {self.metadata['task']}",
                    )
        return self.policy()

    def policy(self) -> Policy:
        """The current global network as a :class:`Policy`."""
        c = self.env_config
        return Policy(
            self._trainer.params(),
            c.obs_height,
            c.obs_width,
            self.metadata,
            hidden=self._trainer.hidden,
            channels=self._trainer.channels,
        )

    @property
    def updates(self) -> int:
        """Shared-Adam updates so far (all runs)."""
        return self._trainer.updates

    @property
    def agent_steps(self) -> int:
        """Agent-steps of training so far (all runs)."""
        return self._trainer.env_steps


def train(**kwargs: Any) -> Policy:
    """``Trainer(**kwargs).train()``."""
    return Trainer(**kwargs).train()

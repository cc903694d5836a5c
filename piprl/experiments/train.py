"""The training protocol: tasks in sequence (NPRL with rotation), the success criterion, checkpoints and resume."""

from __future__ import annotations

import json
import logging
import math
import time
from collections import deque
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import ClassVar

import numpy as np
from tqdm import tqdm

from piprl.agents.learner import EpisodeLog, Learner, LearnerConfig, agent_name
from piprl.agents.policy_agent import CHECKPOINT_FORMAT, CHECKPOINT_FORMATS, POLICY_FORMAT
from piprl.checks import MAX_ENVS, MAX_EPISODES, MAX_HORIZON, Range, check_ranges, whole
from piprl.errors import BadValue
from piprl.experiments.checkpoints import atomic_save, load_latest, saved_copies
from piprl.experiments.settings import FILE_NAME
from piprl.files import remove_stale_temporaries, write_text_atomically
from piprl.navigation.envs import WinOptionEnv
from piprl.navigation.simulator import Mode, SimConfig
from piprl.navigation.tasks import Task, fingerprint_clashes, id_list, load_tasks, select_map_tasks

# the fields a settings file's train and learner sections hold (piprl.experiments.run_config); the rest of a
# training's configuration comes from its options: the tasks, and a program of one's own (--program)
PROTOCOL_FIELDS = ("max_episodes", "window", "min_successes", "min_episodes", "rotation_tasks",
                   "rotation_max_episodes", "checkpoint_every", "num_envs")
LEARNER_FIELDS = ("agent", "ablate", "ppo", "rollout_steps", "seq_len", "seed", "encoding", "turn_world",
                  "action_cost_m", "waypoint_to_wall", "guidance")


@dataclass(frozen=True)
class TrainConfig:
    """The protocol (paper, Sec. 5; DESIGN.md "training").

    Attributes:
        learner: the agent and its PPO.
        tasks: map labels and task ids in training order: ``"A-O"`` (A1…A10, B1…, O10), ``"A,B3"``, ``"U1,U2"``.
        tasks_file: the task file they come from (``piprl tasks generate``; None: the shipped one).
        max_episodes: most episodes per task (paper: 1000).
        window, min_successes: a task ends once at least ``min_successes`` of the last ``window`` episodes
            succeeded (paper: more than 6 of the last 10; the window is a running deque, so seven successes in
            a row end a task after seven episodes).
        min_episodes: no task ends by the criterion before this many episodes (0: the paper's protocol;
            NPRL's rotations keep the criterion alone). Where the criterion is met early (success within the
            horizon is easy for a capable Option), this sets the training budget per task: ``min_episodes ==
            max_episodes`` trains every task exactly that long. ``criterion_episodes`` then records the first
            episode count at or past ``min_episodes`` at which the criterion held.
        rotation_tasks: NPRL only: after each task, retrain on this many random earlier tasks.
        rotation_max_episodes: most episodes of one rotation task (same success criterion).
        mode: environment fidelity for training (``fast``: noiseless motion, true map and paths).
        horizon: most low-level actions per episode (1000, as in evaluation).
        checkpoint_every: also checkpoint every this many episodes within a task.
        num_envs: episodes run side by side (one batched forward per decision step). The protocol stays
            sequential: every running episode is of the current task, the success window takes episodes in
            the order they end, and once the criterion is met no new episode starts; the ones still running
            finish and train (they are counted in ``episodes``, not in ``criterion_episodes``). Before a
            checkpoint the running episodes finish first, so a checkpoint holds no half-run episode.
    """

    learner: LearnerConfig = field(default_factory=LearnerConfig)
    tasks: str = "A-O"
    tasks_file: str | None = None
    max_episodes: int = 1000
    window: int = 10
    min_successes: int = 7
    min_episodes: int = 0
    rotation_tasks: int = 2
    rotation_max_episodes: int = 100
    mode: Mode = "fast"
    horizon: int = 1000
    checkpoint_every: int = 10
    num_envs: int = 4
    sim: SimConfig | None = None

    RANGES: ClassVar[dict[str, Range]] = {
        "max_episodes": whole(1, MAX_EPISODES), "window": whole(1, 1000), "min_successes": whole(1, 1000),
        "min_episodes": whole(0, MAX_EPISODES), "rotation_tasks": whole(0, 1000),
        "rotation_max_episodes": whole(1, MAX_EPISODES), "horizon": whole(1, MAX_HORIZON),
        "checkpoint_every": whole(1, MAX_EPISODES),
        "num_envs": whole(1, MAX_ENVS, why="each environment keeps its own maps in memory")}

    def __post_init__(self):
        check_ranges(self, self.RANGES)
        if self.min_successes > self.window:
            raise BadValue(f"TrainConfig.min_successes: must be at most window = {self.window}, "
                             f"got {self.min_successes}")
        if not 0 <= self.min_episodes <= self.max_episodes:
            raise BadValue(f"min_episodes must lie in [0, max_episodes = {self.max_episodes}], "
                             f"got {self.min_episodes}")
        if self.sim is not None and (self.sim.mode, self.sim.horizon) != (self.mode, self.horizon):
            object.__setattr__(self, "sim", replace(self.sim, mode=self.mode, horizon=self.horizon))

    @property
    def sim_config(self) -> SimConfig:
        """The settings every training environment runs with (``sim`` holds this mode and horizon already)."""
        return self.sim if self.sim is not None else SimConfig(mode=self.mode, horizon=self.horizon)

    def to_dict(self) -> dict:
        from piprl.experiments.settings import settings_form

        return {**asdict(self), "sim": settings_form(self.sim, self.sim_config)}

    @classmethod
    def from_dict(cls, d: dict) -> TrainConfig:
        from piprl.experiments.settings import stored_settings

        default = SimConfig(mode=d.get("mode", cls.mode), horizon=d.get("horizon", cls.horizon))
        # runs from before settings files hold none: they ran under the defaults of their day
        return cls(**{**d, "learner": LearnerConfig.from_dict(d["learner"]),
                      "sim": stored_settings(d.get("sim"), "the run's settings", default)})


@dataclass(frozen=True)
class Stage:
    """One entry of the training sequence: a task, or a rotation revisit of an earlier one (NPRL)."""

    task: str
    kind: str  # "task" or "rotation"


@dataclass
class StageRecord:
    """What one stage used: episodes, successes, wall-clock, environment actions and policy decisions.

    ``criterion_episodes`` is how many episodes had ended when the success criterion was met (the paper's
    "episodes per task"); ``episodes`` also counts those that were still running then and finished.
    """

    task: str
    kind: str
    episodes: int = 0
    criterion_episodes: int | None = None
    successes: int = 0
    solved: bool = False
    seconds: float = 0.0
    actions: int = 0
    neural_decisions: int = 0
    symbolic_decisions: int = 0
    link_state_terminations: int = 0
    window: list = field(default_factory=list)


def select_tasks(spec: str, tasks_file: str | Path | None = None, radio=None) -> list[str]:
    """Task ids in order from map labels/ranges and task ids, comma-separated (``"A-O"``, ``"A,B3,U1"``,
    ``"willow"``), of ``tasks_file`` (None: the paper's, as made under ``radio``)."""
    return [t.id for t in select_map_tasks(spec, load_tasks(tasks_file, radio))]


def plan_stages(cfg: TrainConfig) -> list[Stage]:
    """The whole sequence, fixed by the configuration: tasks in order, NPRL's rotation after each one."""
    tasks = select_tasks(cfg.tasks, cfg.tasks_file, cfg.sim_config.radio)
    rng = np.random.default_rng([cfg.learner.seed, 1])  # its own stream: the plan never depends on training
    stages: list[Stage] = []
    for i, t in enumerate(tasks):
        stages.append(Stage(t, "task"))
        if cfg.learner.agent == "nprl" and i > 0 and cfg.rotation_tasks > 0:
            k = min(cfg.rotation_tasks, i)
            stages += [Stage(tasks[j], "rotation") for j in sorted(rng.choice(i, size=k, replace=False))]
    return stages


def train_tasks(cfg: TrainConfig) -> list[Task]:
    """The tasks a run trains on, in order (:attr:`TrainConfig.tasks` of its task file)."""
    return select_map_tasks(cfg.tasks, load_tasks(cfg.tasks_file, cfg.sim_config.radio))


def check_same_tasks(out: Path, held: dict | None, tasks: list[Task], tasks_file: str | None) -> None:
    """Refuses to resume a run whose checkpoint trained other tasks under the same ids (a task file changed, or the
    default task set did); a checkpoint from before fingerprints cannot be checked, and says so."""
    if held is None:
        logging.getLogger("piprl").warning(
            "%s: the checkpoint predates task fingerprints, so whether it trained the tasks %s names today cannot "
            "be checked", out, tasks_file or "the default task set")
        return
    changed = fingerprint_clashes(held, tasks) + sorted(set(held).symmetric_difference(t.id for t in tasks))
    if changed:
        raise BadValue(f"{out} trained other tasks under the ids {id_list(changed)} than "
                       f"{tasks_file or 'the default task set'} holds now; resume it with the task file it ran "
                       "(--tasks), or train into another --out")


def load_checkpoint(path: Path) -> dict:
    """A training checkpoint: the newest readable of ``checkpoint.pt`` and the copies a crash may leave."""

    def check(ck: dict) -> None:
        if ck.get("format") not in CHECKPOINT_FORMATS:
            raise BadValue(f"format {ck.get('format')!r} is not one of {', '.join(CHECKPOINT_FORMATS)}")
        try:
            TrainConfig.from_dict(ck["train_config"])
            Learner.from_state_dict(ck["learner"])
            int(ck["stage"]), int(ck["episode"])
            [StageRecord(**r) for r in ck["records"]]
        except (KeyError, TypeError, AttributeError, RuntimeError, ValueError) as e:
            first = str(e).strip().splitlines()[-1].strip() if str(e).strip() else ""
            raise BadValue(f"not a checkpoint this piprl can resume ({type(e).__name__}: {first})") from None

    return load_latest(path, check)


class Trainer:
    """Runs a :class:`TrainConfig` into ``out_dir``: ``checkpoint.pt``, ``training.json``, ``policy.pt``,
    ``policy.json``, ``settings.yaml`` (the simulator's settings) and TensorBoard scalars under ``tensorboard/``.

    ``policy.pt`` is rewritten whenever a run stops; ``policy.json`` says how many stages it has seen.
    """

    def __init__(self, config: TrainConfig, out_dir: str | Path, command: str = "", resume: bool = False):
        self.out = Path(out_dir)
        self.checkpoint_path = self.out / "checkpoint.pt"
        tasks = train_tasks(config)
        if resume:
            ck = load_checkpoint(self.checkpoint_path)
            stored = TrainConfig.from_dict(ck["train_config"])  # load_checkpoint checked that it reads
            if stored != config:
                diff = [k for k in asdict(config) if asdict(config)[k] != asdict(stored)[k]]
                raise BadValue(f"{self.out} holds a run with a different configuration ({', '.join(diff)}); "
                                 "resume it with the same options, or train into another --out")
            check_same_tasks(self.out, ck.get("tasks"), tasks, config.tasks_file)
            self.learner = Learner.from_state_dict(ck["learner"])
            self.stage_index, self.episode = int(ck["stage"]), int(ck["episode"])
            self.records = [StageRecord(**r) for r in ck["records"]]
            self.command = ck["command"]
        else:
            held = saved_copies(self.checkpoint_path)
            if held:  # also what a crash leaves (only .prev, or .tmp and .prev): a run to resume, not to overwrite
                raise BadValue(f"{self.out} already holds a training run ({', '.join(p.name for p in held)});"
                                      " pass --resume to continue it, or choose another --out")
            others = [n for n in ("training.json", "policy.pt") if (self.out / n).exists()]
            if others:
                raise BadValue(f"{self.out} holds the files of a training run ({', '.join(others)}) but no "
                                      "checkpoint to resume it from; choose another --out")
            self.learner = Learner(config.learner)
            self.stage_index, self.episode, self.records, self.command = 0, 0, [], command
        self.config = config
        self.stages = plan_stages(config)
        self.task_prints = {t.id: t.fingerprint for t in tasks}  # the checkpoint keeps them for a resume to check
        self._write_settings()
        if resume:  # a crash after the last checkpoint and before training.json may have left it behind
            for name in ("training.json", "policy.json"):
                remove_stale_temporaries(self.out / name)
            self._write_training_json()

    def run(self, progress: bool = True, max_stages: int | None = None, max_episodes: int | None = None,
            max_seconds: float | None = None) -> list[StageRecord]:
        """Train through the remaining stages; returns every stage's record.

        ``max_stages``, ``max_episodes`` (new episodes) and ``max_seconds`` stop the run early, always at an
        episode boundary with a checkpoint written, so ``resume=True`` continues it exactly.
        """
        from torch.utils.tensorboard import SummaryWriter

        self._ep_end = self.episode + max_episodes if max_episodes is not None else None
        self._t_end = time.monotonic() + max_seconds if max_seconds is not None else None
        self.out.mkdir(parents=True, exist_ok=True)
        writer = SummaryWriter(str(self.out / "tensorboard"), purge_step=self.episode or None)
        end = len(self.stages) if max_stages is None else min(len(self.stages), self.stage_index + max_stages)
        bar = tqdm(total=len(self.stages), initial=self.stage_index, unit="task", disable=not progress,
                   desc=f"train {self.config.learner.agent}")
        try:
            while self.stage_index < end:
                if not self._run_stage(self.stages[self.stage_index], writer, bar):
                    self._save()
                    break
                self.stage_index += 1
                self._save()
                bar.update(1)
        finally:
            bar.close()
            writer.close()
        self._write_policy()
        return self.records

    def _out_of_budget(self) -> bool:
        return ((self._ep_end is not None and self.episode >= self._ep_end)
                or (self._t_end is not None and time.monotonic() >= self._t_end))

    def _run_stage(self, stage: Stage, writer, bar) -> bool:
        """Run one stage to its end (``True``) or until the run's budget is spent (``False``)."""
        cfg = self.config
        if len(self.records) <= self.stage_index:  # else a checkpoint stopped inside this stage
            self.records.append(StageRecord(stage.task, stage.kind))
        rec = self.records[self.stage_index]
        cap = cfg.max_episodes if stage.kind == "task" else cfg.rotation_max_episodes
        envs = self._envs(stage.task)
        window = deque(rec.window, maxlen=cfg.window)
        slots: list = [None] * len(envs)
        launched = saved_at = rec.episodes
        stopped = False
        while True:
            if (rec.criterion_episodes is None and sum(window) >= cfg.min_successes
                    and (stage.kind != "task" or rec.episodes >= cfg.min_episodes)):
                rec.criterion_episodes = rec.episodes
            stopped = stopped or self._out_of_budget()
            more = rec.criterion_episodes is None and not stopped and launched < cap
            if more and launched == rec.episodes != saved_at and rec.episodes % cfg.checkpoint_every == 0:
                self._save()  # every running episode has ended: a clean point to checkpoint
                saved_at = rec.episodes
            for i, slot in enumerate(slots):
                # a checkpoint boundary waits until every running episode has ended
                boundary = launched % cfg.checkpoint_every == 0 and launched > rec.episodes
                if slot is None and more and launched < cap and not boundary:
                    order = self.episode + launched - rec.episodes  # this episode's place in the whole run
                    seed = int(np.random.SeedSequence([cfg.learner.seed, order]).generate_state(1)[0])
                    slots[i] = self.learner.begin(envs[i], seed)
                    launched += 1
            running = [i for i, s in enumerate(slots) if s is not None]
            if not running:  # nothing left to run in this stage, or the run's budget is spent
                break
            t0 = time.perf_counter()
            updates = self.learner.updates
            logs = self.learner.advance([slots[i] for i in running])
            rec.seconds += time.perf_counter() - t0
            for i, log in zip(running, logs, strict=True):
                if log is None:
                    continue
                slots[i] = None
                window.append(bool(log.success))
                self._count(rec, log, window)
                self._log(writer, log, updates != self.learner.updates)
                updates = self.learner.updates
                self.episode += 1
                bar.set_postfix_str(f"{stage.task}{'*' if stage.kind == 'rotation' else ''} ep {rec.episodes} "
                                    f"win {sum(window)}/{len(window)}")
        if rec.criterion_episodes is None and rec.episodes < cap:
            return False  # the run's budget stopped it inside this stage
        rec.solved = rec.criterion_episodes is not None
        writer.add_scalar("task/episodes", rec.criterion_episodes or rec.episodes, self.stage_index)
        writer.add_scalar("task/seconds", rec.seconds, self.stage_index)
        writer.add_scalar("task/solved", float(rec.solved), self.stage_index)
        return True

    def _envs(self, task: str) -> list[WinOptionEnv]:
        """``num_envs`` environments of one task, sharing its radio map, distances and Option outcomes."""
        cfg = self.config
        envs = [WinOptionEnv(task, config=cfg.sim_config,
                             tasks_file=cfg.tasks_file) for _ in range(cfg.num_envs)]
        for env in envs[1:]:
            env.sim.share_task_caches(envs[0].sim)
        return envs

    @staticmethod
    def _count(rec: StageRecord, log: EpisodeLog, window: deque) -> None:
        rec.episodes += 1
        rec.successes += int(log.success)
        rec.actions += log.actions
        rec.neural_decisions += log.neural_decisions
        rec.symbolic_decisions += log.symbolic_decisions
        rec.link_state_terminations += int(log.ended_by == "link-state prior")
        rec.window = [bool(w) for w in window]

    def _log(self, writer, log: EpisodeLog, updated: bool) -> None:
        e = self.episode
        writer.add_scalar("episode/success", float(log.success), e)
        writer.add_scalar("episode/actions", log.actions, e)
        writer.add_scalar("episode/policy_return_m", log.policy_return_m, e)
        writer.add_scalar("episode/neural_decisions", log.neural_decisions, e)
        writer.add_scalar("episode/symbolic_decisions", log.symbolic_decisions, e)
        if log.success:
            writer.add_scalar("episode/npl", log.npl, e)
        if log.neural_decisions:
            writer.add_scalar("guidance/replaced_fraction", log.replaced / log.neural_decisions, e)
        if log.weights:  # the importance weights #allowed·π(Ω′) can reach 36
            writer.add_scalar("guidance/weight_mean", float(np.mean(log.weights)), e)
            writer.add_scalar("guidance/weight_max", float(np.max(log.weights)), e)
        if updated:
            for k, v in self.learner.last_stats.items():
                writer.add_scalar(f"loss/{k}", v, self.learner.updates)

    def _save(self) -> None:
        self.out.mkdir(parents=True, exist_ok=True)
        atomic_save({"format": CHECKPOINT_FORMAT, "train_config": self.config.to_dict(),
                      "learner": self.learner.state_dict(), "stage": self.stage_index, "episode": self.episode,
                      "records": [asdict(r) for r in self.records], "command": self.command,
                      "tasks": self.task_prints},
                     self.checkpoint_path)
        self._write_training_json()

    def _write_settings(self) -> None:
        """``settings.yaml``: every setting of the run, the learner's and the protocol's with the simulator's, as
        a file ``--config`` takes back."""
        from piprl.experiments.protocol import EvaluateConfig
        from piprl.experiments.settings import tree_yaml

        text = tree_yaml(self.config.sim_config, {"learner": (self.config.learner, LEARNER_FIELDS),
                                                  "train": (self.config, PROTOCOL_FIELDS),
                                                  "evaluate": (EvaluateConfig(), ("repeats", "seed"))}, comments=False)
        self.out.mkdir(parents=True, exist_ok=True)
        write_text_atomically(self.out / FILE_NAME, text)

    def _write_training_json(self) -> None:
        """``training.json``: what the checkpoint holds, for people and reports."""
        write_text_atomically(self.out / "training.json", json.dumps(
            {"command": self.command, "config": self.config.to_dict(), "stages_done": self.stage_index,
             "stages": len(self.stages), "records": [asdict(r) for r in self.records],
             "tasks": self.task_prints}, indent=1))

    def _write_policy(self) -> None:
        """The policy so far alone, for evaluation, with the command, configuration and progress beside it."""
        meta = {"format": POLICY_FORMAT, "command": self.command, "config": self.config.to_dict(),
                "episodes": self.episode, "stages_done": self.stage_index, "stages": len(self.stages),
                "complete": self.stage_index == len(self.stages)}
        atomic_save({**meta, "model": self.learner.model.state_dict()}, self.out / "policy.pt")
        write_text_atomically(self.out / "policy.json", json.dumps(meta, indent=1))


def config_with(base: TrainConfig, **changes) -> TrainConfig:
    """``base`` with top-level or learner fields changed (``agent=``, ``seed=``, ``max_episodes=`` …)."""
    learner_fields = {k: changes.pop(k) for k in list(changes) if k in LearnerConfig.__dataclass_fields__}
    return replace(base, learner=replace(base.learner, **learner_fields), **changes)


def read_training_json(path: str | Path) -> dict:
    """A run's ``training.json``, its schema checked (an ``InputFileError`` naming the file otherwise): it is
    input when a reproduction reports, or ``train-table`` compares, runs."""
    from piprl.files import InputFileError, read_json

    doc = read_json(path)

    def count(v) -> bool:
        return isinstance(v, int) and not isinstance(v, bool) and 0 <= v < 2**31

    def record(r) -> bool:
        return (isinstance(r, dict) and isinstance(r.get("task"), str) and r.get("kind") in ("task", "rotation")
                and count(r.get("episodes")) and (r.get("criterion_episodes") is None or count(r["criterion_episodes"]))
                and isinstance(r.get("solved"), bool) and isinstance(r.get("seconds"), int | float)
                and not isinstance(r.get("seconds"), bool) and math.isfinite(r["seconds"]))

    if not (isinstance(doc, dict) and count(doc.get("stages_done")) and count(doc.get("stages"))
            and isinstance(doc.get("records"), list) and all(record(r) for r in doc["records"])
            and isinstance(doc.get("config"), dict) and isinstance(doc["config"].get("learner"), dict)):
        raise InputFileError(path, "not the training.json of a piprl training run (stages_done, stages, config, "
                                   "records of task, kind, episodes, criterion_episodes, solved, seconds)")
    return doc


def episodes_table(run_dirs: list[str | Path]) -> str:
    """A Markdown table of episodes and seconds per task for training runs side by side (from ``training.json``).

    Each task's row counts its own stage: the episodes that had ended when its criterion was met (or all of
    them, if it never was); NPRL's rotation revisits are totalled in the last row.
    """
    runs = []
    for d in run_dirs:
        doc = read_training_json(Path(d) / "training.json")
        try:
            name = agent_name(LearnerConfig.from_dict(doc["config"]["learner"]))
        except (KeyError, TypeError, ValueError) as e:
            raise BadValue(f"{Path(d) / 'training.json'}: its learner configuration is not this piprl's "
                           f"({type(e).__name__})") from None
        runs.append((name, doc["records"]))
    tasks = list(dict.fromkeys(r["task"] for _, recs in runs for r in recs if r["kind"] == "task"))
    head = "| task | " + " | ".join(f"{n} episodes | {n} s" for n, _ in runs) + " |"
    lines = [head, "|---|" + "---|---|" * len(runs)]
    totals = [[0, 0.0, 0, 0.0] for _ in runs]
    for t in tasks:
        cells = []
        for (_, recs), tot in zip(runs, totals, strict=True):
            own = next((r for r in recs if r["task"] == t and r["kind"] == "task"), None)
            if own is None:
                cells += ["-", "-"]
                continue
            to_solve = own.get("criterion_episodes")
            n = to_solve if to_solve is not None else own["episodes"]
            cells += [f"{n}" + ("" if own["solved"] else " (not solved)"), f"{own['seconds']:.0f}"]
            tot[0] += n
            tot[1] += own["seconds"]
        lines.append(f"| {t} | " + " | ".join(cells) + " |")
    for (_, recs), tot in zip(runs, totals, strict=True):
        rot = [r for r in recs if r["kind"] == "rotation"]
        tot[2], tot[3] = sum(r["episodes"] for r in rot), sum(r["seconds"] for r in rot)
    lines.append("| all tasks | " + " | ".join(f"{a} | {b:.0f}" for a, b, _, _ in totals) + " |")
    lines.append("| rotation | " + " | ".join(f"{c} | {d:.0f}" for _, _, c, d in totals) + " |")
    return "\n".join(lines)

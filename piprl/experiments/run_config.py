"""The one configuration tree of a run: simulator and radio, the learner with its PPO, training and evaluation.

A settings file (``--config``) and ``--set KEY=VALUE`` reach every part through it. The simulator's and radio's
settings stand at the top level, as they always have (``mode``, ``radio.max_depth``); three sections hold the
rest::

    learner:   the network and its PPO (learner.ppo.learning_rate, learner.encoding, …)
    train:     the training protocol (train.max_episodes, train.rotation_tasks, …)
    evaluate:  the evaluation protocol (evaluate.repeats, evaluate.seed)

A command's own options go over the file (``piprl train --max-episodes 50``), and the file over the defaults.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import dacite

from piprl.agents.learner import LearnerConfig
from piprl.errors import BadValue
from piprl.experiments import settings
from piprl.experiments.protocol import EvaluateConfig
from piprl.experiments.train import LEARNER_FIELDS, PROTOCOL_FIELDS, TrainConfig
from piprl.navigation.simulator import SimConfig

TRAIN_KEYS, LEARNER_KEYS = PROTOCOL_FIELDS, LEARNER_FIELDS


@dataclass(frozen=True)
class RunConfig:
    """Every setting of a run.

    Attributes:
        sim: the simulator and radio (a settings file's top level).
        learner: the network and its PPO (``learner``).
        train: the training protocol (``train``: the fields of :data:`TRAIN_KEYS`).
        evaluate: the evaluation protocol (``evaluate``).
    """

    sim: SimConfig = field(default_factory=SimConfig)
    learner: LearnerConfig = field(default_factory=LearnerConfig)
    train: TrainConfig = field(default_factory=TrainConfig)
    evaluate: EvaluateConfig = field(default_factory=EvaluateConfig)

    def train_config(self, **given) -> TrainConfig:
        """The training protocol with this learner and these settings; ``given`` (a command's options, by
        :class:`TrainConfig` or :class:`LearnerConfig` field) goes over them."""
        from piprl.experiments.train import config_with

        base = replace(self.train, learner=self.learner, sim=self.sim, mode=self.sim.mode, horizon=self.sim.horizon)
        return config_with(base, **given)

    def to_dict(self) -> dict:
        """The settings file's layout: the simulator's settings at the top, then the three sections."""
        learner = {k: v for k, v in dataclasses.asdict(self.learner).items() if k in LEARNER_KEYS}
        return {**settings.settings_to_dict(self.sim), "learner": settings._plain(learner),
                "train": {k: getattr(self.train, k) for k in TRAIN_KEYS},
                "evaluate": dataclasses.asdict(self.evaluate)}

    def yaml(self, comments: bool = True) -> str:
        """As a settings file; with ``comments``, each line says what the setting is (from the docstrings)."""
        return settings.tree_yaml(self.sim, {"learner": (self.learner, LEARNER_KEYS), "train": (self.train, TRAIN_KEYS),
                                             "evaluate": (self.evaluate, ("repeats", "seed"))}, comments)


SECTIONS = {"learner": LearnerConfig, "train": TrainConfig, "evaluate": EvaluateConfig}


def run_config_from_dict(data: Any, source: str = "settings") -> RunConfig:
    """A :class:`RunConfig` from a settings file's nested data; any setting may be left out (it keeps its
    default). A key that does not exist, a value of the wrong type or out of range is a ``BadValue`` naming
    ``source`` and the key as the file spells it (``learner.ppo.learning_rate``)."""
    data = {} if data is None else data
    if not isinstance(data, dict):
        raise BadValue(f"{source}: expected a mapping of settings, got {type(data).__name__}")
    sim = settings.settings_from_dict({k: v for k, v in data.items() if k not in SECTIONS}, source)
    parts: dict[str, Any] = {}
    for name, cls in SECTIONS.items():
        given = data.get(name) or {}
        allowed = {"learner": LEARNER_KEYS, "train": TRAIN_KEYS}.get(name)
        settings._check_keys(cls, given, source, f"{name}.", allowed=allowed)
        # over the section's own defaults: the learner's PPO scales rewards by 0.005, where PPOConfig alone says 1
        given = settings._merge(dataclasses.asdict(cls()), given)
        try:
            parts[name] = dacite.from_dict(cls, given, config=dacite.Config(
                strict=True, cast=[tuple], type_hooks={float: settings._as_float}))
        except dacite.WrongTypeError as e:
            raise BadValue(f"{source}: {name}.{e.field_path}: expected {settings._type_name(e.field_type)}, got "
                           f"{settings.brief(e.value)}") from None
        except dacite.DaciteError as e:
            raise BadValue(f"{source}: {name}: {e}") from None
        except ValueError as e:  # a dataclass's own range check names its class and field
            cls_name, _, rest = str(e).partition(".")
            prefix = {"PPOConfig": f"{name}.ppo", "LearnerConfig": name, "TrainConfig": name,
                      "EvaluateConfig": name}.get(cls_name)
            raise BadValue(f"{source}: {prefix}.{rest}" if prefix else f"{source}: {name}: {e}") from None
    return RunConfig(sim=sim, **parts)


def load_run_config(path: str | Path | None = None, overrides: Sequence[str] = (), classifier_exists: bool = True
                    ) -> tuple[RunConfig, dict]:
    """Every setting of ``path`` (a YAML file, or None for the defaults) with ``overrides`` (``KEY=VALUE``) on
    top; returns them and the nested data that was given, so a caller can tell a default from a choice
    (``classifier_exists``: :func:`~piprl.experiments.settings.load_settings`)."""
    sim, given = settings.load_settings(path, overrides, classifier_exists)  # its classifier's path resolved
    source = f"{path} with --set" if path is not None and overrides else str(path) if path else "--set"
    run = run_config_from_dict({**{k: v for k, v in given.items() if k in SECTIONS}}, source)
    return replace(run, sim=sim), given

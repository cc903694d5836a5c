"""Run settings: the simulator and radio configuration from a YAML file and ``--set`` overrides, checked, stored."""

from __future__ import annotations

import dataclasses
import difflib
import json
import logging
import math
import re
import types
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import dacite
import yaml

from piprl.errors import BadValue
from piprl.files import InputFileError, brief, parse_yaml, read_yaml
from piprl.navigation.simulator import SimConfig

FILE_NAME = "settings.yaml"  # the copy every run folder keeps, loadable with --config
MAX_SET_CHARS = 4096  # one --set value: a number, a name, a short list

# Settings whose default changed how episodes run when they were added, each with the value that runs as piprl
# did before: a stored folder whose settings.yaml lacks one ran under that value, whatever the default is now.
INTRODUCED = {"planner.turn_commit_deg": 0.0, "planner.berth_m": 0.0, "link_state_bias": 0.0}
# a settings file's sections beside the simulator's settings: the learner, training and evaluation
# (piprl.experiments.run_config reads them; the simulator's part ignores them)
SECTION_NAMES = ("learner", "train", "evaluate")


def settings_to_dict(config: SimConfig) -> dict:
    """Plain nested data (tuples as lists): the form stored in run folders and JSON reports."""
    return _plain(dataclasses.asdict(config))


def settings_from_dict(data: Any, source: str = "settings") -> SimConfig:
    """A :class:`SimConfig` from nested mappings that may leave any setting out (it keeps its default).

    An unknown key, a value of the wrong type or out of range is a ``ValueError`` that names ``source`` and the
    key as the file spells it (``radio.max_depth``). Integers are taken for float settings, and so are strings
    such as ``28e9``, which YAML 1.1 reads as text.
    """
    data = {} if data is None else data
    _check_keys(SimConfig, data, source, "")
    data = {k: v for k, v in data.items() if k not in SECTION_NAMES}  # the run's (piprl.experiments.run_config)
    try:
        config = dacite.from_dict(SimConfig, data, config=dacite.Config(
            strict=True, cast=[tuple], type_hooks={float: _as_float}))
    except dacite.WrongTypeError as e:
        raise BadValue(f"{source}: {e.field_path}: expected {_type_name(e.field_type)}, got {e.value!r}") from None
    except dacite.DaciteError as e:
        raise BadValue(f"{source}: {e}") from None
    except ValueError as e:  # a dataclass's own range check names its class and field
        raise BadValue(f"{source}: {_as_key(str(e))}") from None
    for key, value in leaves(settings_to_dict(config)):
        if isinstance(value, float) and not math.isfinite(value):
            raise BadValue(f"{source}: {key}: must be a finite number, got {value}")
    return config


def parse_overrides(items: Sequence[str]) -> dict:
    """``["radio.max_depth=3", "mode=fast"]`` as nested data; each value is read as YAML (``3``, ``true``,
    ``[1, 2]``, ``null``)."""
    out: dict = {}
    for item in items:
        key, eq, text = item.partition("=")
        if not eq or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*", key.strip()):
            raise BadValue(f"--set {item!r}: expected KEY=VALUE with a dotted key, e.g. radio.max_depth=3")
        if len(text) > MAX_SET_CHARS:
            raise BadValue(f"--set {key.strip()}: the value is {len(text):,} characters; a setting's value is at "
                             f"most {MAX_SET_CHARS:,}")
        try:
            value = parse_yaml(text, f"--set {key.strip()}")
        except InputFileError as e:
            raise BadValue(f"--set {key.strip()}: the value is {e.detail}") from None
        *parents, leaf = key.strip().split(".")
        node = out
        for p in parents:
            node = node.setdefault(p, {})
            if not isinstance(node, dict):
                raise BadValue(f"--set {item!r}: {p} is given a value and settings inside it")
        node[leaf] = value
    return out


def read_settings_file(path: str | Path) -> dict:
    """A settings file's nested data (empty for an empty file); bad YAML is an error with its line and column."""
    data = read_yaml(path)
    if data is not None and not isinstance(data, dict):
        raise InputFileError(path, f"expected a mapping of settings (mode: fast, radio: {{max_depth: 3}}, …), "
                                   f"got a {type(data).__name__}")
    return data or {}


def radio_worlds() -> dict[str, Path]:
    """The radio worlds that ship with piprl, by name: settings files ``--config NAME`` selects
    (``docs/radio.md``, "Two radio worlds")."""
    from importlib import resources

    folder = Path(str(resources.files("piprl.radio") / "data" / "worlds"))
    return {p.stem: p for p in sorted(folder.glob("*.yaml"))}


def radio_world_of(radio) -> str | None:
    """The name of the bundled radio world whose radio settings are exactly ``radio`` (a ``RadioConfig``), or None."""
    for name, path in radio_worlds().items():
        if settings_from_dict(read_settings_file(path), str(path)).radio == radio:
            return name
    return None


def settings_file(path: str | Path) -> Path:
    """A ``--config`` value as a file: a path, or the name of a bundled radio world (``physical``, ``wan``). A bare
    name that is neither is a ``BadValue`` listing the worlds."""
    p = Path(path)
    if p.exists() or p.suffix or len(p.parts) > 1:
        return p  # a missing file is the reader's error, with its path
    worlds = radio_worlds()
    if p.name in worlds:
        return worlds[p.name]
    raise BadValue(f"--config {brief(str(path))}: no such file, and no radio world of that name (the worlds that "
                   f"ship: {', '.join(worlds)})")


def load_settings(path: str | Path | None = None, overrides: Sequence[str] = (), classifier_exists: bool = True
                  ) -> tuple[SimConfig, dict]:
    """The settings of ``path`` (a YAML file, a bundled radio world's name, or None for the defaults) with
    ``overrides`` (``KEY=VALUE``) on top; returns them and the nested data that was given, so a caller can tell
    a default from a choice. A ``classifier`` that names no file is refused, unless ``classifier_exists`` is
    False: training the classifier a settings file names (``piprl radio classifier --train``) makes it."""
    path = settings_file(path) if path is not None else None
    given = read_settings_file(path) if path is not None else {}
    from piprl.radio.classifier import SHIPPED, classifier_file

    if isinstance(given.get("classifier"), str) and given["classifier"] not in SHIPPED:
        given["classifier"] = str((Path(path).parent / given["classifier"]).resolve())  # relative to the file
    over = parse_overrides(overrides)
    if isinstance(over.get("classifier"), str) and over["classifier"] not in SHIPPED:
        over["classifier"] = str(Path(over["classifier"]).resolve())
    given = _merge(given, over)
    source = f"{path} with --set" if path is not None and overrides else str(path) if path else "--set"
    config = settings_from_dict(given, source)
    if classifier_exists and config.classifier is not None and not classifier_file(config.classifier).is_file():
        raise BadValue(f"{source}: classifier: no such file {config.classifier} (a path, or a shipped classifier's "
                       f"name: {', '.join(SHIPPED)})")
    return config, given


def world_settings(name: str, **changes) -> SimConfig:
    """The settings of the bundled radio world ``name`` (``quick``, ``physical``, ``wan``: its radio and its
    link-state classifier), with ``changes`` (:class:`SimConfig` fields) over them."""
    config, _ = load_settings(name)
    return dataclasses.replace(config, **changes)


def stored_settings(data: Any, source: str, default: SimConfig) -> SimConfig | None:
    """A stored configuration's settings (its ``sim``): None where they are ``default``, so that a run left at
    the defaults reads back as it was made.

    Stored configurations hold their settings whole (:func:`settings_form`). Before the wan world became the
    default radio, one left at the defaults held null instead, and the defaults were then the quick world's: a
    null reads as the quick world's settings, the radio that run traced in.
    """
    if data is None:
        return dataclasses.replace(world_settings("quick"), mode=default.mode, horizon=default.horizon)
    config = settings_from_dict(data, source)
    return None if config == default else config


def settings_as_run(data: Any, source: str) -> SimConfig:
    """A stored reproduction's or benchmark's settings as the run used them (:func:`stored_settings`, with the
    defaults where it left them)."""
    return stored_settings(data, source, SimConfig()) or SimConfig()


def settings_form(config: SimConfig | None, default: SimConfig) -> dict:
    """The stored form of a configuration's settings (None: ``default``), whole: :func:`stored_settings` reads it."""
    return settings_to_dict(config if config is not None else default)


def check_classifier(config: SimConfig) -> bool:
    """Whether full mode's link-state classifier was trained under ``config.radio``; if not, say so: its
    estimates were learnt on other radio maps (train one with ``piprl radio classifier --train --config …``)."""
    from piprl.radio.classifier import LinkStateClassifier

    held = LinkStateClassifier.load(config.classifier, config.radio).info.get("radio_config")
    if held == config.radio.digest():
        return True
    logging.getLogger("piprl").warning(
        "the link-state classifier (%s) was trained under other radio settings; train one under these with "
        "`piprl radio classifier --train --config … --out W.pt` and give it as classifier: W.pt",
        config.classifier or "the shipped one")
    return False


def write_settings(config: SimConfig, folder: str | Path) -> Path:
    """``folder/settings.yaml``: every setting, so the run can be repeated with ``--config`` on that file."""
    path = Path(folder) / FILE_NAME
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(settings_yaml(config, comments=False))
    return path


def changed_settings(config: SimConfig, base: SimConfig = SimConfig(), ignore: tuple[str, ...] = ()) -> list[str]:
    """``key=value`` of every setting that differs from ``base`` (the defaults), in file order, leaving out the
    keys in ``ignore`` (an evaluation stamps its ``mode`` on its own)."""
    held = dict(leaves(settings_to_dict(base)))
    return [f"{k}={v if isinstance(v, str) else json.dumps(v)}" for k, v in leaves(settings_to_dict(config))
            if held.get(k, object()) != v and k not in ignore]


def stored_changes(folder: str | Path, changes: list[str]) -> list[str]:
    """The settings a stored run folder ran under that differ from today's defaults, as :func:`changed_settings`
    gives them (``mode`` left out): read from its ``settings.yaml``, which holds every setting, so that a default
    changed since still shows (a folder without one has its ``run.json``'s list, ``changes``); a setting of
    :data:`INTRODUCED` the folder does not name ran at its old value. Settings this piprl does not know leave
    ``changes`` as they are; a file that is not YAML piprl reads is an ``InputFileError`` naming it."""
    path = Path(folder) / FILE_NAME
    held = read_yaml(path) if path.exists() else None  # an unreadable file is an error naming it, not a guess
    try:
        held = held if held is not None or path.exists() else parse_overrides(changes)
        old = parse_overrides([f"{k}={json.dumps(v)}" for k, v in INTRODUCED.items()])
        return changed_settings(settings_from_dict(_merge(old, held), str(path)), ignore=("mode",))
    except (ValueError, TypeError, AttributeError):  # settings of another piprl's: the folder's list stands
        return list(changes)


def settings_yaml(config: SimConfig = SimConfig(), comments: bool = True) -> str:
    """The settings as YAML; with ``comments``, each line says what the setting is (from the docstrings)."""
    text = yaml.dump(settings_to_dict(config), Dumper=_Dumper, sort_keys=False, default_flow_style=False)
    if not comments:
        return text
    return commented(text, _field_docs(SimConfig, ""))


SECTION_TITLES = {"learner": "the network and its PPO", "train": "the training protocol (piprl train)",
                  "evaluate": "the evaluation protocol (piprl evaluate)"}


def tree_yaml(sim: SimConfig, sections: dict[str, tuple[Any, Sequence[str]]], comments: bool = True) -> str:
    """Every setting of a run as a settings file: the simulator's at the top, then each section, ``name ->
    (dataclass instance, the fields it holds)``, its lines commented from the instance's class docstrings."""
    text, docs = settings_yaml(sim, comments), {}
    data = {}
    for name, (obj, keys) in sections.items():
        data[name] = _plain({k: dataclasses.asdict(obj)[k] if dataclasses.is_dataclass(getattr(obj, k)) else
                             getattr(obj, k) for k in keys})
        docs[name] = SECTION_TITLES.get(name, "")
        docs.update({f"{name}.{k}": v for k, v in _field_docs(type(obj), "").items() if k.split(".")[0] in keys})
    rest = yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=False)
    return text + (commented(rest, docs) if comments else rest)


def commented(text: str, docs: dict[str, str]) -> str:
    """YAML ``text`` with ``  # doc`` after each line whose dotted key ``docs`` describes."""
    lines, stack = [], []
    for line in text.splitlines():
        indent = (len(line) - len(line.lstrip())) // 2
        name = line.strip().split(":", 1)[0]
        stack[indent:] = [name]
        doc = docs.get(".".join(stack))
        lines.append(f"{line}  # {doc}" if doc else line)
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------------------------------------ helpers
class _Dumper(yaml.SafeDumper):
    """Sections as blocks, one setting a line; lists (``rx_offset_cells``) inline."""


_Dumper.add_representer(list, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=True))


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def leaves(d: dict, prefix: str = ""):
    """``(key, value)`` for every value of nested dicts that is not a dict, nested keys joined by dots."""
    for k, v in d.items():
        if isinstance(v, dict):
            yield from leaves(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}", v


def _merge(a: dict, b: dict) -> dict:
    out = dict(a)
    for k, v in b.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _as_float(value):
    if isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value  # reported by the type check, with its key
    return value


def _hints(cls) -> dict[str, Any]:
    """A dataclass's fields and their types (its ``ClassVar`` tables, such as ``RANGES``, are not settings)."""
    hints = typing.get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls)}


def _dataclass_of(tp) -> type | None:
    """The dataclass a field holds (``X`` or ``X | None``), or None."""
    if dataclasses.is_dataclass(tp):
        return tp
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        found = [a for a in typing.get_args(tp) if dataclasses.is_dataclass(a)]
        return found[0] if found else None
    return None


def _sections() -> dict[str, str]:
    """Class name → the key its section has in a settings file (``RadioConfig`` → ``radio``)."""
    out = {}

    def walk(cls, prefix):
        out[cls.__name__] = prefix.rstrip(".")
        for f, tp in _hints(cls).items():
            if (sub := _dataclass_of(tp)) is not None:
                walk(sub, f"{prefix}{f}.")

    walk(SimConfig, "")
    return out


def _as_key(message: str) -> str:
    """``"RadioConfig.max_depth: …"`` → ``"radio.max_depth: …"``."""
    cls, dot, rest = message.partition(".")
    section = _sections().get(cls)
    if not dot or section is None:
        return message
    return f"{section}.{rest}" if section else rest


def _check_keys(cls, data, source: str, prefix: str, allowed: tuple[str, ...] | None = None) -> None:
    """Every key of ``data`` is a field of ``cls`` (of ``allowed`` when given), nested sections too."""
    if not isinstance(data, dict):
        raise BadValue(f"{source}: {prefix.rstrip('.') or 'the settings'}: expected a mapping of settings, got "
                       f"{brief(data)}")
    hints = _hints(cls)
    if allowed is not None:
        hints = {k: v for k, v in hints.items() if k in allowed}
    if not prefix:  # the top level: the run's sections stand beside the simulator's settings
        hints = {**hints, **dict.fromkeys(SECTION_NAMES)}
    for key, value in data.items():
        if not prefix and key in SECTION_NAMES:
            continue  # checked by piprl.experiments.run_config
        if key not in hints:
            near = difflib.get_close_matches(str(key), list(hints), n=1)
            hint = f"; did you mean {prefix}{near[0]}?" if near else f"; {prefix.rstrip('.') or 'the top level'} has " \
                                                                     f"{', '.join(hints)}"
            raise BadValue(f"{source}: unknown setting {prefix}{key}{hint}")
        sub = _dataclass_of(hints[key])
        if sub is not None and value is not None:
            _check_keys(sub, value, source, f"{prefix}{key}.")


def _type_name(tp) -> str:
    if typing.get_origin(tp) is typing.Literal:
        return "one of " + ", ".join(repr(a) for a in typing.get_args(tp))
    if typing.get_origin(tp) in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in typing.get_args(tp))
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        if len(set(args)) == 1:
            return f"a list of {len(args)} {_type_name(args[0]).removeprefix('a ')}s"
        return f"a list of {len(args)}: " + ", ".join(_type_name(a) for a in args)
    names = {bool: "true or false", int: "a whole number", float: "a number", str: "text", type(None): "null"}
    return names.get(tp, getattr(tp, "__name__", str(tp)))


def _field_docs(cls, prefix: str) -> dict[str, str]:
    """Dotted key → the first sentence its class docstring's ``Attributes:`` section gives it."""
    out: dict[str, str] = {}
    doc = (cls.__doc__ or "").split("Attributes:", 1)
    entries: dict[str, str] = {}
    if len(doc) == 2:
        name = None
        for line in doc[1].splitlines():
            m = re.match(r"\s{8}([a-z_][a-z0-9_, ]*):\s*(.*)", line)
            if m:
                names, text = m.groups()
                name = [n.strip() for n in names.split(",")]
                for n in name:
                    entries[n] = text
            elif name and line.strip() and line.startswith(" " * 12):
                for n in name:
                    entries[n] += " " + line.strip()
    for f, tp in _hints(cls).items():
        if f in entries:
            out[f"{prefix}{f}"] = entries[f].replace("``", "").split(". ")[0].rstrip(".")
        if (sub := _dataclass_of(tp)) is not None:
            out.update(_field_docs(sub, f"{prefix}{f}."))
    return out


def setting_ranges(cls=SimConfig, prefix: str = "") -> dict[str, Any]:
    """Dotted key → the :class:`~piprl.checks.Range` of every numeric setting below ``cls`` (docs/limits.md)."""
    out: dict[str, Any] = {}
    ranges = getattr(cls, "RANGES", {})
    for f in dataclasses.fields(cls):
        if f.name in ranges:
            out[f"{prefix}{f.name}"] = ranges[f.name]
        if (sub := _dataclass_of(_hints(cls)[f.name])) is not None:
            out.update(setting_ranges(sub, f"{prefix}{f.name}."))
    return out


def ranges_table() -> str:
    """The Markdown table of every setting's range that docs/limits.md holds."""
    rows = ["| setting | range | why |", "|---|---|---|"]
    rows += [f"| `{key}` | {r} | {r.why} |" for key, r in setting_ranges().items()]
    return "\n".join(rows)

"""Run settings: a YAML file and --set overrides, checked against the dataclasses, reaching every command."""

from __future__ import annotations

import json
import logging

import pytest

from piprl.cli import main
from piprl.errors import BadValue
from piprl.experiments.reproduce import ReproduceConfig
from piprl.experiments.settings import (
    changed_settings,
    leaves,
    load_settings,
    parse_overrides,
    radio_worlds,
    settings_from_dict,
    settings_to_dict,
    settings_yaml,
    world_settings,
)
from piprl.experiments.train import TrainConfig
from piprl.files import InputFileError
from piprl.navigation.simulator import SimConfig
from piprl.navigation.task_generator import TaskGenerator, save_tasks
from piprl.navigation.tasks import MapTasks, check_task_radio
from piprl.radio.config import RadioConfig
from tests.navigation.test_own_maps import START, TARGETS


def test_the_defaults_round_trip_through_yaml(tmp_path):
    assert settings_from_dict(settings_to_dict(SimConfig())) == SimConfig()
    path = tmp_path / "run.yaml"
    path.write_text(settings_yaml())  # with its comments
    assert load_settings(path) == (SimConfig(), settings_to_dict(SimConfig()))
    assert changed_settings(SimConfig()) == []


def test_a_file_changes_what_it_names_and_keeps_the_rest(tmp_path):
    path = tmp_path / "run.yaml"
    path.write_text("mode: fast\nradio:\n  max_depth: 3\n  frequency_hz: 28e9  # YAML 1.1 reads this as text\n"
                    "  rx_offset_cells: [1, 0]\ndetector: null\n")
    config, given = load_settings(path, ["radio.max_depth=4", "planner.radius_m=0.12"])
    assert config.mode == "fast" and config.radio.max_depth == 4 and config.planner.radius_m == 0.12
    assert config.radio.frequency_hz == 28e9 and config.radio.rx_offset_cells == (1, 0) and config.detector is None
    assert config.radio.tx_power_dbm == RadioConfig().tx_power_dbm and given["radio"]["max_depth"] == 4
    assert changed_settings(config) == ["mode=fast", "radio.max_depth=4", "radio.rx_offset_cells=[1, 0]",
                                        "planner.radius_m=0.12", "detector=null"]


def test_an_integer_for_a_float_names_the_same_radio_maps():
    config = settings_from_dict({"radio": {"frequency_hz": 28_000_000_000, "tx_power_dbm": 23}})
    assert isinstance(config.radio.frequency_hz, float) and config.radio.digest() == RadioConfig().digest()


@pytest.mark.parametrize("data, message", [
    ({"radio": {"max_depht": 3}}, "unknown setting radio.max_depht; did you mean radio.max_depth?"),
    ({"radioo": {}}, "unknown setting radioo; did you mean radio?"),
    ({"planner": {"nosuch": 1}}, "unknown setting planner.nosuch; planner has radius_m, stg_cells,"),
    ({"radio": {"max_depth": "x"}}, "radio.max_depth: expected a whole number, got 'x'"),
    ({"radio": {"max_depth": -1}}, "radio.max_depth: must be a whole number in [0, 10], got -1"),
    ({"radio": {"tx_height_m": 3.5}}, "radio.tx_height_m: must be below the ceiling"),
    ({"radio": {"rx_offset_cells": [1, 2, 3]}}, "radio.rx_offset_cells: expected a list of 2 whole numbers"),
    ({"radio": 3}, "radio: expected a mapping of settings, got 3"),
    ({"mode": "slow"}, "mode: expected one of 'full', 'fast', got 'slow'"),
    ({"horizon": 0}, "horizon: must be a whole number in [1, 100,000], got 0"),
    ({"planner": {"radius_m": float("inf")}}, "planner.radius_m: must be a number in (0, 2], got inf"),
    ({"slam": {"scan_matching": "yes"}}, "slam.scan_matching: expected true or false, got 'yes'"),
])
def test_a_wrong_setting_is_named_as_the_file_spells_it(data, message):
    with pytest.raises(ValueError, match=r"^run\.yaml: ") as e:
        settings_from_dict(data, "run.yaml")
    assert message in str(e.value)


def test_a_malformed_file_says_where(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("radio:\n  max_depth: [3\n")
    with pytest.raises(InputFileError, match=r"bad\.yaml:3: not YAML piprl reads: expected ',' or ']'"):
        load_settings(bad)
    bad.write_text("- mode: fast\n")
    with pytest.raises(InputFileError, match="expected a mapping of settings"):
        load_settings(bad)
    with pytest.raises(InputFileError, match="no such file"):
        load_settings(tmp_path / "missing.yaml")
    with pytest.raises(ValueError, match="expected KEY=VALUE"):
        parse_overrides(["radio.max_depth"])
    assert parse_overrides(["mode=fast", "radio.rx_offset_cells=[1, 2]"]) == {
        "mode": "fast", "radio": {"rx_offset_cells": [1, 2]}}


def test_config_show_prints_a_file_that_loads(tmp_path, capsys):
    assert main(["config", "show"]) == 0
    out = capsys.readouterr().out
    assert "  max_depth: 6  # most interactions per path" in out
    undocumented = [line for line in out.splitlines() if line.strip() and "  # " not in line]
    assert undocumented == [], "every setting and section says what it is"
    (tmp_path / "run.yaml").write_text(out)
    assert main(["config", "show", "--config", str(tmp_path / "run.yaml"), "--set", "radio.max_depth=2",
                 "--plain"]) == 0
    out = capsys.readouterr().out
    assert "  max_depth: 2\n" in out and "#" not in out.splitlines()[0]
    assert out.splitlines()[-1] == "# differs from the defaults: radio.max_depth=2"
    assert main(["config", "show", "--set", "radio.max_depht=2"]) == 2
    assert "did you mean radio.max_depth?" in capsys.readouterr().err


def test_train_and_reproduce_configurations_keep_their_settings():
    sim = settings_from_dict({"planner": {"radius_m": 0.12}})
    cfg = TrainConfig(mode="fast", horizon=40, sim=sim)
    assert (cfg.sim.mode, cfg.sim.horizon) == ("fast", 40) and cfg.sim_config.planner.radius_m == 0.12
    assert TrainConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg
    assert TrainConfig.from_dict(json.loads(json.dumps(TrainConfig().to_dict()))) == TrainConfig()
    # a run from before settings, or one at the defaults before the wan world was the default: the quick world's
    legacy = {k: v for k, v in TrainConfig().to_dict().items() if k != "sim"}
    assert TrainConfig.from_dict(legacy) == TrainConfig(sim=world_settings("quick")) != TrainConfig()
    assert TrainConfig.from_dict({**legacy, "sim": None}).sim.radio == world_settings("quick").radio
    rc = ReproduceConfig(sim=sim)
    assert ReproduceConfig.from_dict(json.loads(json.dumps(rc.to_dict()))) == rc
    assert rc.train_config("piprl").sim_config.planner.radius_m == 0.12
    assert ReproduceConfig.from_dict(json.loads(json.dumps(ReproduceConfig().to_dict()))) == ReproduceConfig()
    legacy = {k: v for k, v in ReproduceConfig().to_dict().items() if k != "sim"}
    assert ReproduceConfig.from_dict(legacy) == ReproduceConfig(sim=world_settings("quick"))
    legacy["train"]["sim"] = None  # as a reproduction stored its protocol before
    assert ReproduceConfig.from_dict(legacy) == ReproduceConfig(sim=world_settings("quick"))
    with pytest.raises(ValueError, match="leave mode and horizon out"):
        ReproduceConfig(sim=SimConfig(mode="fast"))


def test_a_task_file_made_under_other_radio_settings_is_said(tmp_path, caplog):
    path = tmp_path / "tasks.json"
    save_tasks([MapTasks("offices", "offices.yaml", START, TARGETS)], path, RadioConfig(), TaskGenerator())
    assert check_task_radio(path, RadioConfig())
    with caplog.at_level(logging.WARNING, logger="piprl"):
        assert not check_task_radio(path, RadioConfig(max_depth=2))
    assert "chosen under other radio settings" in caplog.text


def test_the_shipped_task_file_and_classifier_were_made_under_the_default_radio():
    # RadioConfig gained crossing_order later; at "second" (what piprl did before) it is left out of the hash
    from piprl.radio.classifier import LinkStateClassifier, default_weights_path

    assert check_task_radio(None, RadioConfig())
    assert LinkStateClassifier.load(default_weights_path()).info["radio_config"] == RadioConfig().digest()
    assert RadioConfig(crossing_order="one").digest() != RadioConfig().digest()


def test_radio_settings_reach_the_radio_commands(tmp_path, capsys):
    plan = tmp_path / "room.json"
    plan.write_text(json.dumps({"bounds_m": [0, 0, 4, 3], "walls": [[[0, 0], [4, 0], [4, 0.1], [0, 0.1]],
                                                                   [[0, 2.9], [4, 2.9], [4, 3], [0, 3]]]}))
    cache = tmp_path / "cache"
    for extra in ([], ["--set", "radio.max_depth=1"]):
        assert main(["radio", "build", str(plan), "--tx", "1.0,1.5", "--cache-dir", str(cache), "--config", "quick",
                     *extra]) == 0
    assert len(list((cache / "radio").glob("*.npz"))) == 2  # one radio map per radio configuration
    capsys.readouterr()
    assert main(["radio", "build", str(plan), "--tx", "1.0,1.5", "--set", "radio.samples_per_src=0"]) == 2
    assert "radio.samples_per_src: must be a whole number in [1, 10,000,000], got 0" in capsys.readouterr().err


def test_a_classifier_of_ones_own_is_a_setting(tmp_path, caplog):
    from piprl.experiments.settings import check_classifier
    from piprl.radio.classifier import LinkStateClassifier

    shipped = LinkStateClassifier.load()
    (tmp_path / "models").mkdir()
    LinkStateClassifier(shipped.weights, {**shipped.info, "radio_config": "another"}).save(tmp_path / "models" / "w.pt")
    run = tmp_path / "run.yaml"
    run.write_text("classifier: models/w.pt\n")  # relative to the settings file
    config, _ = load_settings(run)
    assert config.classifier == str(tmp_path / "models" / "w.pt")
    assert check_classifier(SimConfig())
    with caplog.at_level(logging.WARNING, logger="piprl"):
        assert not check_classifier(config)
    assert "was trained under other radio settings" in caplog.text
    from piprl.navigation.simulator import WinSimulator
    from piprl.navigation.tasks import task_by_id

    assert WinSimulator(task_by_id("U1"), config).classifier.info["radio_config"] == "another"  # full mode's
    run.write_text("classifier: models/none.pt\n")
    with pytest.raises(ValueError, match="classifier: no such file"):
        load_settings(run)


def test_every_numeric_setting_has_a_range_and_the_docs_list_it():
    """Each int or float setting below SimConfig is in its class's RANGES, and docs/limits.md holds the table."""
    import typing
    from pathlib import Path

    from piprl.experiments.settings import ranges_table, setting_ranges

    numeric = [k for k, v in leaves(settings_to_dict(SimConfig())) if isinstance(v, int | float)
               and not isinstance(v, bool)]
    missing = [k for k in numeric if k not in setting_ranges()
               and not k.startswith("radio.rx_offset_cells")]  # a pair, checked on its own
    assert not missing, missing
    docs = (Path(__file__).resolve().parents[2] / "docs" / "limits.md").read_text()
    assert ranges_table() in docs, "docs/limits.md: paste the table of piprl.experiments.settings.ranges_table()"
    assert typing.get_type_hints(SimConfig)  # the walk above reads the annotations


def test_the_radio_worlds_ship_and_load_by_name():
    worlds = radio_worlds()
    assert set(worlds) == {"physical", "quick", "wan"}
    physical, _ = load_settings("physical")
    wan, given = load_settings("wan", ["radio.seed=7"])
    assert physical.radio.wall_material == "plasterboard"
    quick, _ = load_settings("quick")
    assert physical.radio.samples_per_src == wan.radio.samples_per_src > quick.radio.samples_per_src
    assert quick.radio.wall_material == "plasterboard" and quick.radio.max_depth == 5
    assert wan.radio.wall_material == wan.radio.furniture_material == "wan_drywall" and wan.radio.max_depth == 6
    assert wan.radio.seed == 7 and given["radio"]["max_depth"] == 6
    assert len({physical.radio.digest(), wan.radio.digest(), quick.radio.digest()}) == 3
    assert load_settings("wan")[0].radio == SimConfig().radio  # the default radio is the wan world's
    with pytest.raises(BadValue, match=r"no radio world of that name .*physical, quick, wan"):
        load_settings("wann")


@pytest.mark.parametrize("world", ["physical", "quick", "wan"])
def test_each_radio_world_carries_its_own_link_state_classifier(world):
    """Its full mode reads link states with a classifier trained on its own radio maps, named beside the file."""
    from piprl.experiments.settings import check_classifier
    from piprl.radio.classifier import LinkStateClassifier, classifier_file

    physical = load_settings(world)[0]
    assert physical.classifier == world  # by name, so a stored run's settings load on any checkout
    assert classifier_file(world).name == f"{world}_classifier.pt" and check_classifier(physical)
    assert settings_from_dict(settings_to_dict(physical)) == physical
    assert load_settings(None, [f"classifier={world}"])[0].classifier == world
    assert LinkStateClassifier.load(world).info["radio_config"] == physical.radio.digest()
    with pytest.raises(BadValue, match=r"no such file \S*physicall \(a path, or a shipped classifier.s name: wan, "):
        load_settings(None, ["classifier=physicall"])


def test_config_show_prints_a_world(capsys):
    assert main(["config", "show", "--config", "wan", "--plain"]) == 0
    out = capsys.readouterr().out
    assert "wall_material: wan_drywall" in out and "max_depth: 6" in out


def test_a_reproductions_report_names_its_radio_world():
    from piprl.experiments.reproduce import _settings_text

    physical = load_settings("physical")[0]
    text = _settings_text(settings_to_dict(physical))
    assert text.startswith("the radio world `physical` (`--config physical`): ") and "`radio.max_depth=5`" in text
    assert _settings_text(settings_to_dict(SimConfig())) == "the radio world `wan` (`--config wan`): the defaults"
    assert "radio world" not in _settings_text(settings_to_dict(load_settings(None, ["radio.max_depth=4"])[0]))
    assert _settings_text(None).startswith("the radio world `quick`")  # a run from before the wan default

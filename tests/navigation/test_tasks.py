"""The shipped task files: the generator's 3/3/4 targets of the right classes per map (made under the default wan
world, the physical world and the quick world), reachable, far enough; the quick world's targets as other radio
worlds class them."""

from __future__ import annotations

import numpy as np
import pytest

from piprl.files import read_json
from piprl.navigation.task_generator import CLASS_QUOTA, TaskGenerator
from piprl.navigation.tasks import load_tasks, select_map_tasks, task_by_id
from piprl.radio.radiomap import LinkState
from piprl.world import BUNDLED_MAPS, load_bundled

TASKS = load_tasks("quick")  # as `piprl tasks generate` made them under the quick world; relabelled sets keep these
GENERATED = {"paper": load_tasks("paper"), "quick": TASKS, "physical": load_tasks("physical")}  # each under its world


def test_every_map_has_tasks():
    for maps in GENERATED.values():
        assert sorted(maps) == [e.label for e in BUNDLED_MAPS]


@pytest.mark.parametrize("name,label", [(n, label) for n, maps in GENERATED.items() for label in sorted(maps)])
def test_targets_per_class_reachable_and_far(name, label):
    m = GENERATED[name][label]
    classes = [t.link_state for t in m.targets]
    assert classes == [LinkState.LOS] * 3 + [LinkState.NLOS1] * 3 + [LinkState.NLOS2] * 4
    assert [t.id for t in m.targets] == [f"{label}{i}" for i in range(1, 11)]
    plan = load_bundled(m.scene)
    geo = plan.geodesic_distance_m(m.start.x_m, m.start.y_m)
    rows, cols = plan.world_to_cell([t.x_m for t in m.targets], [t.y_m for t in m.targets])
    d = geo[rows, cols]
    assert np.isfinite(d).all()
    assert (d >= TaskGenerator().min_geodesic_m - 0.05).all()
    np.testing.assert_allclose(d, [t.geodesic_m for t in m.targets], atol=0.01)
    assert sum(CLASS_QUOTA.values()) == 10


def test_task_lookup():
    assert task_by_id("p7").id == "P7" and task_by_id("P7").scene == "Woonsocket"
    with pytest.raises(KeyError, match="no task 'P11'"):
        task_by_id("P11")


def test_tasks_are_named_by_map_range_or_id_in_the_order_given():
    maps = load_tasks()
    assert [t.id for t in select_map_tasks("G7, u1", maps)] == ["G7", "U1"]
    assert [t.id for t in select_map_tasks("U1,U", maps)] == ["U1"] + [f"U{i}" for i in range(2, 11)]  # each once
    assert len(select_map_tasks("P-U", maps)) == 60
    with pytest.raises(KeyError, match="no task 'G11'"):
        select_map_tasks("G11", maps)
    with pytest.raises(KeyError, match="no map 'Z'"):
        select_map_tasks("Z", maps)


def test_a_range_of_task_ids_names_one_maps_tasks():
    maps = load_tasks()
    assert [t.id for t in select_map_tasks("G5-G7,U", maps)] == ["G5", "G6", "G7"] + [f"U{i}" for i in range(1, 11)]
    assert [t.id for t in select_map_tasks("g9–10", maps)] == ["G9", "G10"]  # the end's label may be left out
    assert [t.id for t in select_map_tasks("A3-A3", maps)] == ["A3"]
    for spec, message in (("A1-B3", "runs from map A into map B.*'A1-A10,B1-B3'"),
                          ("A5-A3", "empty task range 'A5-A3'"),
                          ("A1-A11", "no task 'A11'; map A has A1"),
                          ("A1-Z3", "task range 'A1-Z3' ends in no task: no tasks for map 'Z'")):
        with pytest.raises(KeyError, match=message):
            select_map_tasks(spec, maps)


def test_the_unseen_split_ships_a_task_file_of_its_own():
    """``--tasks unseen``: every bundled building of the split has its ten targets (ids label1 … label10, 3 LOS,
    3 first-order, 4 higher-order NLOS), chosen under the default radio, and every candidate it left out is named
    with the reason."""
    from piprl.navigation.tasks import check_task_radio, load_tasks, task_by_id, task_file
    from piprl.radio import RadioConfig
    from piprl.world.maps import UNSEEN_MAPS

    maps = load_tasks("unseen")
    assert list(maps) == [e.label for e in UNSEEN_MAPS]
    for label, m in maps.items():
        assert [t.id for t in m.targets] == [f"{label}{i}" for i in range(1, 11)]
        assert [t.link_state for t in m.targets] == [1] * 3 + [2] * 3 + [3] * 4
    dropped = read_json(task_file("unseen"))["dropped"]
    assert len(maps) + len(dropped) == 46  # the 45 Gibson grids beyond the paper's 21, and the Willow wing
    assert not set(dropped) & set(maps) and all(isinstance(v, str) and v for v in dropped.values())
    assert task_by_id("willow7", "unseen").scene == "willow_wing"
    assert check_task_radio("unseen", RadioConfig())
    assert load_tasks("paper") == load_tasks()


@pytest.mark.parametrize("world,name", [("physical", "physical_relabelled"), ("wan", "wan_relabelled")])
def test_a_relabelled_set_holds_the_quick_worlds_targets_as_another_world_classes_them(world, name):
    """``piprl tasks relabel`` carried the quick world's starts and targets into another world: the same places,
    each target's class read under that world's radio, every change recorded."""
    from piprl.experiments.settings import load_settings
    from piprl.navigation.tasks import task_file

    relabelled, doc = load_tasks(name), read_json(task_file(name))
    assert doc["radio_config"] == load_settings(world)[0].radio.digest()
    assert doc["relabelled"]["from"] == "tasks_quick_v2.json"
    assert doc["relabelled"]["from_radio_config"] == read_json(task_file("quick"))["radio_config"]
    assert list(relabelled) == list(TASKS)
    changed = {}
    for label, m in TASKS.items():
        p = relabelled[label]
        assert (p.scene, p.start) == (m.scene, m.start)
        for a, b in zip(m.targets, p.targets, strict=True):
            assert (a.id, a.x_m, a.y_m, a.geodesic_m) == (b.id, b.x_m, b.y_m, b.geodesic_m)
            if a.link_state != b.link_state:
                changed[a.id] = [a.link_state, b.link_state]
    assert changed == doc["relabelled"]["changed"]


def test_each_radio_world_takes_the_papers_set_made_under_its_radio():
    """With no task file a command reads the A–U set made under its radio: the default (wan) world's under the name
    ``paper``, the physical and quick worlds' by name. The wan world's relabelled set (the quick world's targets) is
    made under the default radio too, and is not taken without its name."""
    from piprl.experiments.settings import load_settings
    from piprl.navigation.tasks import check_task_radio, paper_task_set, task_file
    from piprl.radio.config import RadioConfig

    assert load_tasks("paper") == load_tasks("wan") == load_tasks(None, RadioConfig())
    assert paper_task_set(RadioConfig()) == "paper" and paper_task_set(load_settings("wan")[0].radio) == "paper"
    assert check_task_radio(None, RadioConfig()) and check_task_radio("wan_relabelled", RadioConfig())
    doc = read_json(task_file("paper"))
    assert doc["radio_config"] == RadioConfig().digest() and "relabelled" not in doc
    assert load_tasks("wan_relabelled") != load_tasks("paper")
    assert load_tasks("physical_generated") == load_tasks("physical")  # the name its runs recorded before the switch
    for world in ("physical", "quick"):
        radio = load_settings(world)[0].radio
        assert paper_task_set(radio) == world and load_tasks(None, radio) == load_tasks(world)
        assert check_task_radio(None, radio)

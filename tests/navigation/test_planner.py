"""The waypoint Option's planner and controller: inflation that agrees with the robot, a map kept current cell
by cell, ways that take the short route, and the failures the old Option had."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from scipy import ndimage

from piprl.experiments.settings import world_settings
from piprl.navigation.inflation import InflatedMap, inflate, inflated_at
from piprl.navigation.kernels import clear_run_m
from piprl.navigation.planner import Planner, PlannerConfig
from piprl.navigation.simulator import WinSimulator
from piprl.navigation.tasks import Target, Task, load_tasks
from piprl.programs.vocabulary import WAYPOINT_ANGLES_DEG
from piprl.world import Action, CellClass, FloorPlan, Pose, Robot, RobotConfig, load_bundled
from piprl.world.maps import BUNDLED_MAPS
from piprl.world.robot import wrap_deg
from tests.conftest import box_room


@pytest.mark.parametrize("entry", BUNDLED_MAPS, ids=lambda e: e.label)
def test_inflation_is_the_robots_own_collision_test(entry):
    # no cell the planner allows is one where the robot's disc overlaps an obstacle, and the reverse
    plan = load_bundled(entry.scene)
    assert np.array_equal(inflate(~plan.free, 0.10, plan.resolution_m), ~plan.traversable(0.10))


@pytest.mark.parametrize("squeeze_m, berth_m", [(0.05, 0.0), (0.05, 0.05), (0.0, 0.05)])
def test_inflated_map_kept_current_cell_by_cell(squeeze_m, berth_m):
    plan = load_bundled("Hometown")
    h, w = plan.shape
    m = InflatedMap(~plan.free, 0.10, 0.05, squeeze_m=squeeze_m, berth_m=berth_m)
    rng = np.random.default_rng(0)
    obstacle = ~plan.free
    for _ in range(10):
        cells = rng.integers(0, h * w, 300)
        obstacle = obstacle.copy()
        obstacle.ravel()[cells] = rng.random(300) < 0.5
        m.update(cells, obstacle.ravel()[cells])
    assert np.array_equal(m.soft(0, h, 0, w), inflate(obstacle, 0.10 + berth_m, 0.05))
    assert np.array_equal(m.hard(0, h, 0, w), inflate(obstacle, 0.10 - squeeze_m, 0.05))
    r, c = m.nearest_free(0, 0)
    assert not m.hard(r, r + 1, c, c + 1)[0, 0]


def test_the_nearest_free_cell_is_the_nearest_one_searched_or_looked_up():
    # a blocked waypoint's goal cell: a window search once returned a free cell in the window's corner although
    # a nearer one lay just outside it (Bowlus (14, 300): 38.3 cells away where one is 37.7 away)
    plan = load_bundled("Bowlus")
    h, w = plan.shape
    m = InflatedMap(~plan.free, 0.10, plan.resolution_m)
    blocked = m.hard(0, h, 0, w)
    distance = ndimage.distance_transform_edt(blocked)
    rows, cols = np.nonzero(blocked)
    pick = np.random.default_rng(0).choice(len(rows), 400, replace=False)
    cells = [(14, 300), *zip(rows[pick].tolist(), cols[pick].tolist(), strict=True)]
    searched = [m.nearest_free(r, c) for r, c in cells]
    for (r, c), (fr, fc) in zip(cells, searched, strict=True):
        assert not blocked[fr, fc]
        assert math.hypot(fr - r, fc - c) == pytest.approx(distance[r, c])
    table = m.nearest_table()
    for r, c in cells:  # a current table is used
        assert m.nearest_free(r, c) == (table[0, r, c], table[1, r, c])
        assert math.hypot(table[0, r, c] - r, table[1, r, c] - c) == pytest.approx(distance[r, c])
    version = m.version
    m.set(np.flatnonzero(plan.free)[-1:], True)  # a changed map (far from the cell) searches again
    assert m.version > version and m.nearest_free(14, 300) == searched[0]


def corridor_task(plan: FloorPlan, start: Pose, target_xy) -> Task:
    return Task("Z", plan.name, start, Target("Z1", *target_xy, 1, 0.0))


def test_the_robots_own_and_visited_cells_are_never_blocked():
    plan = box_room(81, 61)
    obstacle = ~plan.free
    m = InflatedMap(obstacle, 0.10, 0.05)
    planner = Planner(plan, m)
    planner.visit(1.0, -1.0)
    r, c = planner.cell(1.0, -1.0)
    m.set(np.array([(r - 1) * plan.shape[1] + c + 2]), True)  # a mark right in front of the robot
    f = planner.field(planner.goal_cell((3.0, -1.0)), (r, c))
    assert f is not None and np.isfinite(f.distance[r - f.window[0], c - f.window[2]])
    assert not f.blocked[r - f.window[0] - 1:r - f.window[0] + 2, c - f.window[2] - 1:c - f.window[2] + 2].any()


def test_a_collision_marks_only_what_is_ahead():
    plan = box_room(81, 61)
    planner = Planner(plan, InflatedMap(~plan.free, 0.10, 0.05))
    cells = planner.collision_cells(Pose(2.0, -1.5, 0.0))
    assert len(cells) == 3
    for r, c in cells:
        x, y = plan.cell_to_world(r, c)
        assert float(x) > 2.0 and math.hypot(float(x) - 2.0, float(y) + 1.5) < 0.2


def test_a_window_the_way_leaves_grows_only_as_far_as_the_way_needs():
    # robot and goal 4 m apart on either side of a wall whose gap lies 1.6-2.2 m below the line between them
    cells = box_room(161, 161).cells.copy()
    cells[:, 79:82] = CellClass.WALL
    cells[112:126, 79:82] = CellClass.NAVIGABLE
    plan = FloorPlan(cells, 0.05, (0.0, 0.0), "gap")
    fields = {}
    for growth in (3.0, 1.5):
        planner = Planner(plan, InflatedMap(~plan.free, 0.10, 0.05), PlannerConfig(squeeze_m=0.0, window_growth=growth))
        fields[growth] = planner.field((80, 120), (80, 40))
    (r0, r1, _, _), (q0, q1, _, _) = fields[3.0].window, fields[1.5].window
    assert (r1 - r0, q1 - q0) == (2 * 60 + 1, 2 * 45 + 1)  # margins 20 -> 60 cells, and 20 -> 30 -> 45
    d3, d15 = (f.distance[80 - f.window[0], 40 - f.window[2]] for f in (fields[3.0], fields[1.5]))
    assert d15 == pytest.approx(d3) and 5.0 < d15 < 6.0  # the same way through the gap
    with pytest.raises(ValueError, match=r"PlannerConfig\.window_growth"):
        PlannerConfig(window_growth=1.0)


def test_unreachable_is_found_by_a_check_not_a_search():
    cells = box_room(121, 121).cells.copy()
    cells[58:62, :] = CellClass.WALL  # the far half is sealed off
    plan = FloorPlan(cells, 0.05, (0.0, 0.0), "sealed")
    sim = WinSimulator(corridor_task(plan, Pose(1.5, -1.5, 0.0), (4.5, -1.5)), world_settings("quick", mode="fast"),
                       plan=plan)
    sim.reset(np.random.default_rng(0))
    result = sim.drive_to((1.5, -4.5), max_steps=200)
    assert result.reason == "unreachable" and len(result.actions) == 1  # one turn: time passes, then it stops


# the old Option's failures, on the geometry of task file v1 (scene, start, target): the regressions stay put
# whatever later task files choose
V1 = {"P3": ("Woonsocket", (9.65, -11.95, 100.0), (6.5, -11.05)),
      "P1": ("Woonsocket", (9.65, -11.95, 100.0), (8.0, -9.25)),
      "Q1": ("Dryville", (11.9, -12.55, 20.0), (13.55, -9.4)),
      "Q2": ("Dryville", (11.9, -12.55, 20.0), (13.25, -9.85)),
      "T3": ("Colebrook", (17.6, -12.85, -10.0), (14.9, -10.6)),
      "U2": ("Hometown", (11.45, -11.2, -100.0), (12.5, -14.05)),
      "R1": ("Dunmor", (11.0, -13.6, 60.0), (11.75, -16.6)),
      "S2": ("Hambleton", (14.9, -15.25, 50.0), (13.7, -11.8)),
      "U7": ("Hometown", (11.45, -11.2, -100.0), (13.85, -16.75)),
      "U1": ("Hometown", (11.45, -11.2, -100.0), (11.15, -15.4)),
      # a target behind a squeeze: from this heading the controller steps into a pocket it can only leave backwards
      "P9": ("Woonsocket", (14.0, -8.5, 90.0), (6.35, -10.75))}


def v1_task(task_id: str) -> Task:
    scene, start, target = V1[task_id]
    return Task(task_id[0], scene, Pose(*start), Target(task_id, *target, 1, 0.0))


def oracle(task_id: str, mode: str, seed: int = 0) -> WinSimulator:
    sim = WinSimulator(v1_task(task_id), world_settings("quick", mode=mode))
    sim.reset(np.random.default_rng(seed))
    while not sim.done:
        sim.drive_to(sim.target_xy, max_steps=sim.config.horizon)
    return sim


def test_p3_fast_mode_no_longer_stalls():
    # the old Option pushed into an inflated obstacle for 952 actions and hit the horizon on P3
    sim = oracle("P3", "fast")
    blocked = sum(1 for a, b in zip(sim.path, sim.path[1:], strict=False)
                  if (a.x_m, a.y_m) == (b.x_m, b.y_m) and a.heading_deg == b.heading_deg)
    assert sim.success and sim.actions <= 1.3 * sim.fewest_actions and blocked == 0


def test_no_swings_on_line_of_sight_targets():
    # grazing furniture used to swing the short-term goal 60-94° and cost 5-9 turns each time
    for task_id in ("P1", "Q1", "Q2", "T3", "U2"):
        sim = oracle(task_id, "fast")
        turns = [b.heading_deg - a.heading_deg for a, b in zip(sim.path, sim.path[1:], strict=False)
                 if a.heading_deg != b.heading_deg]
        reversals = sum(1 for a, b in itertools.pairwise(turns) if a * b < 0)
        assert sim.success and sim.actions <= 1.35 * sim.fewest_actions, task_id
        assert reversals <= 3, (task_id, reversals)


def test_oracle_reaches_every_target_in_fast_mode():
    tasks = [t for m in load_tasks().values() for t in m.tasks()]
    assert len(tasks) == 210
    failed = []
    for task in tasks:
        sim = WinSimulator(task, world_settings("quick", mode="fast"))
        sim.reset(np.random.default_rng(0))
        while not sim.done:
            sim.drive_to(sim.target_xy, max_steps=sim.config.horizon)
        if not sim.success or sim.actions >= sim.config.horizon:
            failed.append(task.id)
    assert not failed


def test_fast_mode_runs_of_actions_equal_one_decision_per_action():
    for task_id in ("R1", "S2", "U7"):
        runs = []
        for batch in (True, False):
            sim = WinSimulator(v1_task(task_id), world_settings("quick", mode="fast"))
            sim.batch = batch
            sim.reset(np.random.default_rng(0))
            rng = np.random.default_rng(1)
            seq = []
            for _ in range(25):
                p = sim.pose_estimate
                a = math.radians(float(WAYPOINT_ANGLES_DEG[rng.integers(36)]))
                r = sim.drive_to((p.x_m + 2.5 * math.cos(a), p.y_m + 2.5 * math.sin(a)))
                seq.append((r.reason, r.actions))
            runs.append((seq, sim.path))
        assert runs[0] == runs[1], task_id


def test_fast_mode_replays_an_option_it_has_seen():
    sim = WinSimulator(v1_task("U1"), world_settings("quick", mode="fast"))
    out = []
    for _ in range(2):
        sim.reset(np.random.default_rng(0))
        out.append([sim.drive_to((12.5, -13.0)), sim.drive_to((11.0, -14.5))])
        out[-1].append(list(sim.path))
    assert out[0] == out[1] and len(sim._memo) == 2


def test_sliding_along_a_wall():
    plan = box_room(41, 41)  # inner wall edge at x = 1.925 m
    start = Pose(1.70, -1.0, 45.0)  # 45° into the wall on the right
    stops = Robot(plan, start, np.random.default_rng(0), RobotConfig.noiseless(slide=False)).step(Action.FORWARD)
    slides = Robot(plan, start, np.random.default_rng(0), RobotConfig.noiseless(slide=True)).step(Action.FORWARD)
    assert stops.collided and slides.collided
    assert slides.pose.y_m - start.y_m > stops.pose.y_m - start.y_m + 0.05  # it went on along the wall
    assert plan.distance_to_obstacle_m(slides.pose.x_m, slides.pose.y_m) >= 0.10


def test_fast_mode_senses_depth_and_maps_only_when_asked():
    sim = WinSimulator(v1_task("U1"), world_settings("quick", mode="fast"))
    sim.reset(np.random.default_rng(0))
    sim.drive_to((12.5, -13.0))
    assert sim._slam is None  # nobody asked
    explored = sim.slam.explored.sum()  # built now, from every pose so far
    assert explored > 100 and sim._slam_poses == len(sim.path)


def test_an_option_caught_in_a_loop_ends_instead_of_spending_its_budget():
    for batch in (True, False):
        sim = WinSimulator(v1_task("P9"), world_settings("quick", mode="fast"))
        sim.batch = batch
        sim.reset(np.random.default_rng(0))
        result = sim.drive_to(sim.target_xy, max_steps=1000)
        # into the pocket and out again until a pose is held the third time, not 1000 actions of it
        assert result.reason == "unreachable" and len(result.actions) < 150, (batch, len(result.actions))


def test_a_pose_estimate_past_the_edge_of_a_cropped_map_is_planned_from_the_nearest_cell():
    # a cropped SLAM map's floor runs off the grid; SLAM's estimate of a robot at the edge can lie beyond it
    cells = np.full((40, 120), CellClass.NAVIGABLE, dtype=np.int8)
    cells[:2], cells[-2:] = CellClass.WALL, CellClass.WALL  # a corridor open at both ends
    plan = FloorPlan(cells, 0.05, (0.0, 0.0), "open corridor")
    planner = Planner(plan, InflatedMap(~plan.free, 0.10, 0.05))
    outside = Pose(5.99, -1.0, 180.0)  # 0.04 m east of the last column's centre, rounds to column 120 of 120
    assert planner.cell(outside.x_m, outside.y_m)[1] == 120 and planner.grid_cell(outside.x_m, outside.y_m)[1] == 119
    f = planner.field((20, 10), planner.grid_cell(outside.x_m, outside.y_m), 0.25)
    assert f is not None and planner.short_term_goal(f, outside) is not None


def test_the_last_step_is_taken_without_turning_to_face_the_waypoint():
    # 0.3 m from the waypoint and 40° off: one forward step ends 0.19 m from it, within arrive_m (0.25 m);
    # the controller used to turn four times first
    plan = box_room(81, 61)
    task = Task("Z", plan.name, Pose(2.0, -1.5, 0.0), Target("Z1", 3.5, -1.5, 1, 0.0))
    for mode in ("fast", "full"):
        sim = WinSimulator(task, world_settings("quick", mode=mode), plan=plan)
        sim.reset(np.random.default_rng(0))
        a = math.radians(40.0)
        result = sim.drive_to((2.0 + 0.3 * math.cos(a), -1.5 + 0.3 * math.sin(a)))
        assert result.reason == "arrived" and result.actions == (Action.FORWARD,), mode


def test_inflation_at_a_few_cells_is_the_whole_maps():
    plan = load_bundled("Hometown")
    rng = np.random.default_rng(0)
    obstacle = ~plan.free
    obstacle.ravel()[rng.integers(obstacle.size, size=2000)] = True
    rows, cols = rng.integers(plan.shape[0], size=5000), rng.integers(plan.shape[1], size=5000)
    rows[:50], cols[:50] = 0, rng.integers(plan.shape[1], size=50)  # the grid's edge counts as an obstacle
    for radius in (0.10, 0.15):
        whole = inflate(obstacle, radius, plan.resolution_m)
        got = inflated_at(obstacle, rows, cols, radius, plan.resolution_m)
        assert np.array_equal(got, whole[rows, cols]) and got.any() and not got.all()


@pytest.mark.parametrize("unknown_speed, through", [(1.0, "unknown"), (0.25, "known")])
def test_unknown_speed_weighs_what_the_robot_has_not_seen(unknown_speed, through):
    # a wall across the room with two gaps: the nearer one lies in what the robot has not seen yet
    plan = box_room(81, 61)
    cells = plan.cells.copy()
    cells[:, 40] = CellClass.WALL
    cells[2:9, 40] = cells[50:59, 40] = CellClass.NAVIGABLE
    plan = FloorPlan(cells, 0.05, (0.0, 0.0), "two gaps")
    explored = np.ones(plan.shape, dtype=bool)
    explored[:16] = False  # y above -0.8 m, the nearer gap's side of the room
    config = PlannerConfig(unknown_speed=unknown_speed, margin_m=3.0)  # a window holding both gaps
    planner = Planner(plan, InflatedMap(~plan.free, 0.10, 0.05), config, explored=explored)
    robot = planner.cell(0.5, -1.3)
    f = planner.field(planner.goal_cell((3.5, -1.3)), robot)
    way = f.descend(robot[0] - f.window[0], robot[1] - f.window[2], 400)[:, 0] + f.window[0]
    assert (way.min() < 16) == (through == "unknown")


@pytest.mark.parametrize("replan_on_berth", [True, False])
def test_a_way_is_planned_again_when_the_berth_or_the_radius_closes_in(replan_on_berth):
    # a way straight across an open room; an obstacle then appears 3 cells beside it (the way's cells come
    # within the berth, 0.125 m < 0.15 m, not within the radius), later one 2 cells beside it (0.075 m < 0.10 m)
    plan = box_room(81, 61)
    config = PlannerConfig(squeeze_m=0.05, berth_m=0.05, replan_on_berth=replan_on_berth)
    inflated = InflatedMap(~plan.free, 0.10, 0.05, squeeze_m=0.05, berth_m=0.05)
    planner = Planner(plan, inflated, config)
    robot, goal = planner.cell(0.5, -1.5), planner.goal_cell((3.5, -1.5))
    f = planner.field(goal, robot)
    way = f.descend(robot[0] - f.window[0], robot[1] - f.window[2], 400)
    assert (way[:, 0] + f.window[0] == robot[0]).all()  # straight along the robot's row
    w = plan.shape[1]
    inflated.set(np.array([(robot[0] - 3) * w + robot[1] + 20]), True)
    again = planner.field(goal, robot)
    assert (again is not f) == replan_on_berth
    inflated.set(np.array([(robot[0] + 2) * w + robot[1] + 30]), True)
    assert planner.field(goal, robot) is not again  # within the radius: planned again either way


@pytest.mark.parametrize("bad", [dict(unknown_speed=0.0), dict(unknown_speed=1.5), dict(unknown_free_m=-1.0)])
def test_planner_settings_out_of_range_are_refused(bad):
    with pytest.raises(ValueError, match=r"PlannerConfig\.unknown"):
        PlannerConfig(**bad)


def test_unknown_speed_reads_slams_explored_cells_in_full_mode_only():
    planner = PlannerConfig(unknown_speed=0.25)
    full = WinSimulator(v1_task("U1"), world_settings("quick", mode="full", planner=planner))
    full.reset(np.random.default_rng(0))
    assert full.planner.explored is full.slam.explored  # the same array, so it follows what SLAM sees
    full.drive_to((12.5, -13.0))
    assert full.actions > 0
    fast = WinSimulator(v1_task("U1"), world_settings("quick", mode="fast", planner=planner))
    fast.reset(np.random.default_rng(0))
    assert fast.planner.explored is None  # the true map: nothing is unknown


def test_a_turn_in_place_keeps_its_direction_in_full_mode():
    # with the aim about behind the robot, noisy turns flipped it from side to side: the old controller turned
    # back in place 59 times on P9 seed 0 and 96 times on R7 seed 2 (231 and 447 actions, 50 and 64 the fewest)
    from piprl.agents.baselines import OracleAgent
    from piprl.experiments.evaluate import run_episode
    from piprl.navigation.envs import WinOptionEnv

    def reversals(task_id: str, seed: int, commit_deg: float) -> tuple[int, bool]:
        base = world_settings("quick", mode="full")
        config = dataclasses.replace(base, planner=dataclasses.replace(base.planner, turn_commit_deg=commit_deg))
        env = WinOptionEnv(task_id, mode="full", config=config)
        episode = run_episode(env, OracleAgent(), seed)
        turns = []
        for a, b in itertools.pairwise(env.unwrapped.sim.path):
            moved = math.hypot(b.x_m - a.x_m, b.y_m - a.y_m) >= 0.05
            turn = wrap_deg(b.heading_deg - a.heading_deg)
            turns.append(0 if moved or abs(turn) < 1 else math.copysign(1, turn))
        return sum(1 for a, b in itertools.pairwise(turns) if a * b < 0), episode.success

    for task_id, seed in (("P9", 0), ("R7", 2)):
        assert reversals(task_id, seed, 0.0)[0] >= 40  # as ANS's controller decides: afresh at every turn
        kept, found = reversals(task_id, seed, PlannerConfig().turn_commit_deg)
        assert found and kept <= 10, (task_id, kept)


def test_a_robot_given_the_buildings_map_plans_on_it_and_explores_nothing():
    # R7's target lies behind two walls: on an unknown map the oracle first tries the room nearer the target
    # (284 actions at seed 0, 64 the fewest); given the map it drives the way round at once (61)
    from piprl.agents.baselines import OracleAgent
    from piprl.experiments.evaluate import run_episode
    from piprl.navigation.envs import WinOptionEnv
    from piprl.perception.slam import SlamConfig

    actions = {}
    for known in (False, True):
        config = world_settings("quick", mode="full", slam=SlamConfig(known_map=known))
        env = WinOptionEnv("R7", mode="full", config=config)
        env.reset(seed=0)
        sim = env.unwrapped.sim
        assert np.array_equal(sim.slam.obstacle_map(), sim.true_obstacles) == known
        episode = run_episode(env, OracleAgent(), 0)
        assert episode.success
        actions[known] = episode.actions / episode.fewest_actions
    assert actions[True] < 1.5 < 2.0 < actions[False], actions
    fast = WinSimulator(v1_task("U1"), world_settings("quick", mode="fast", slam=SlamConfig(known_map=True)))
    fast.reset(np.random.default_rng(0))
    assert np.array_equal(fast.slam.obstacle_map(), fast.true_obstacles)  # what an agent reading the map sees


def test_aoa_clearance_is_where_the_robots_disc_fits_without_the_berth():
    # with the berth inside it, reverse AoA's waypoints fell 5 cm short of where the robot fits (PiPRL's LOS NPL
    # rose from 1.06 to 1.09 at 20 repeats)
    sim = WinSimulator(v1_task("U1"), world_settings("quick", mode="full"))
    sim.reset(np.random.default_rng(0))
    sim.drive_to((12.5, -13.0), 20)
    p, res = sim.pose_estimate, sim.plan.resolution_m
    fits = inflate(sim.obstacles(), 0.10, res)
    h, w = sim.plan.shape
    one = np.zeros((1, 2), dtype=np.int64)
    shorter = 0
    for angle in range(-180, 180, 10):
        a = math.radians(angle)
        want = clear_run_m(fits, one, *sim.plan.grid_frame, p.x_m, p.y_m, math.cos(a), math.sin(a), 200, 10.0)
        assert sim.clearance_m(angle) == want
        berth = clear_run_m(sim.inflated.soft(0, h, 0, w), one, *sim.plan.grid_frame, p.x_m, p.y_m, math.cos(a),
                            math.sin(a), 200, 10.0)
        shorter += berth < want
    assert shorter > 0  # the planner's soft map does keep the berth

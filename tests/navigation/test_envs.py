"""The WIN environments: Gymnasium's checker, determinism, the Option, NPL on an ideal run."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import piprl  # noqa: F401  (registers the environments)
from piprl.agents.baselines import WanAgent
from piprl.experiments.evaluate import run_episode
from piprl.experiments.settings import world_settings
from piprl.navigation.envs import EXPLORE, WAYPOINT, WinLowLevelEnv, WinOptionEnv, WinWaypointEnv
from piprl.navigation.tasks import Target, Task
from piprl.programs.vocabulary import WAYPOINT_ANGLES_DEG
from piprl.world import CellClass, FloorPlan, Pose
from tests.conftest import QUICK, box_room

SMALL_TASK = "U1"  # Hometown, the smallest bundled map


@pytest.mark.parametrize("mode", ["full", "fast"])
@pytest.mark.parametrize("env_id", ["piprl/WinWaypoint-v0", "piprl/WinOption-v0", "piprl/WinLowLevel-v0"])
def test_check_env(env_id, mode):
    env = gym.make(env_id, task=SMALL_TASK, mode=mode, config=QUICK)
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("mode", ["full", "fast"])
def test_same_seed_same_episode(mode):
    env = WinWaypointEnv(SMALL_TASK, mode=mode, config=QUICK)

    def episode(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in [3, 20, 35, 10]:
            obs, r, term, trunc, info = env.step(a)
            out += [obs, np.array([r]), np.array(info["true_pose"])]
            if term or trunc:
                break
        return np.concatenate([np.ravel(o) for o in out])

    np.testing.assert_array_equal(episode(5), episode(5))
    if mode == "full":
        assert not np.array_equal(episode(5), episode(6))


def corridor_task(plan: FloorPlan, start: Pose, target_xy) -> Task:
    return Task("Z", plan.name, start, Target("Z1", *target_xy, 1, 0.0))


def test_ideal_los_corridor_has_npl_one():
    plan = box_room(221, 41)  # an 11 m × 2 m corridor
    plan = FloorPlan(plan.cells, 0.05, (0.0, 0.0), "corridor")
    env = WinOptionEnv(corridor_task(plan, Pose(1.0, -1.0, 0.0), (9.5, -1.0)), mode="fast", plan=plan, config=QUICK)
    ep = run_episode(env, WanAgent(), seed=0)
    assert ep.success and ep.fewest_actions == 32
    assert ep.npl == pytest.approx(1.0)


def test_option_reaches_a_waypoint_around_a_corner():
    cells = box_room(121, 121).cells.copy()  # 6 m × 6 m with a wall from the left, gap on the right
    cells[58:62, :95] = CellClass.WALL
    plan = FloorPlan(cells, 0.05, (0.0, 0.0), "corner")
    for mode in ("fast", "full"):
        env = WinLowLevelEnv(corridor_task(plan, Pose(1.5, -1.5, 0.0), (1.5, -4.5)), mode=mode, plan=plan, config=QUICK)
        env.reset(seed=0)
        result = env.sim.drive_to((1.5, -4.5), max_steps=300)
        p = env.sim.robot.pose
        assert result.reason in ("arrived", "success"), (mode, result.reason)
        assert np.hypot(p.x_m - 1.5, p.y_m + 4.5) < 0.6
        assert min(q.x_m for q in env.sim.path[len(env.sim.path) // 3:]) < 4.5  # it went round the wall's end
        assert max(q.x_m for q in env.sim.path) > 4.6


def test_option_reports_unreachable():
    cells = box_room(121, 121).cells.copy()
    cells[58:62, :] = CellClass.WALL  # the far half is sealed off
    plan = FloorPlan(cells, 0.05, (0.0, 0.0), "sealed")
    env = WinLowLevelEnv(corridor_task(plan, Pose(1.5, -1.5, 0.0), (4.5, -1.5)), mode="fast", plan=plan, config=QUICK)
    env.reset(seed=0)
    assert env.sim.drive_to((1.5, -4.5), max_steps=200).reason == "unreachable"


def test_clearance_along_a_ray_stops_a_robot_radius_before_the_wall():
    plan = box_room(121, 61)  # 6 m × 3 m; the inner wall faces are 0.1 m from the outer edge
    env = WinWaypointEnv(corridor_task(plan, Pose(1.0, -1.5, 0.0), (5.0, -1.5)), mode="fast", plan=plan, config=QUICK)
    env.reset(seed=0)
    # free cells end at x = 5.9 m (column 118); the robot's 0.1 m disc must fit at each 5 cm step
    assert env.sim.clearance_m(0.0) == pytest.approx(4.75, abs=0.051)
    assert env.sim.clearance_m(180.0) == pytest.approx(0.85, abs=0.051)
    assert env.sim.clearance_m(90.0) == pytest.approx(1.3, abs=0.051)


def test_exploring_baselines_run_an_episode():
    # WAN explores outside LOS/1-NLOS and V-SLAM until it sees the target: both plan frontiers on the map
    from piprl.agents.baselines import VSlamAgent, WanConfig

    for mode in ("fast", "full"):
        env = WinOptionEnv("U7", mode=mode, config=world_settings("quick", mode=mode, horizon=120))
        for agent in (WanAgent(), WanAgent(WanConfig(replan_actions=None)), VSlamAgent()):
            ep = run_episode(env, agent, seed=0)
            assert ep.actions <= 120 and (ep.success or ep.actions == 120)


def test_option_actions_and_what_info_tells_the_agent():
    env = WinOptionEnv(SMALL_TASK, mode="full", config=QUICK)
    _, info = env.reset(seed=1)
    assert "target_xy_m" not in info and info["path_estimate_m"].shape == (0, 2)
    x, y, _ = info["program_state"]["pose_estimate"]
    _, r, _, _, info = env.step((WAYPOINT, np.array([x + 0.6, y])))
    k = len(info["low_level_actions"])
    assert info["path_estimate_m"].shape == (k, 2) and k == info["actions"]
    np.testing.assert_allclose(info["path_estimate_m"][-1], info["program_state"]["pose_estimate"][:2])
    assert info["waypoint_xy_m"] == pytest.approx((x + 0.6, y))
    assert r == pytest.approx(-env.sim.distance_to_target_m(x + 0.6, y))
    *_, info = env.step((EXPLORE, 0))
    assert info["option_end"] in ("arrived", "budget", "unreachable", "success", "horizon")
    assert "detection" in info and (info["detection"] is None or len(info["detection"]) == 2)


def test_reset_options_reveal_the_target_and_cap_the_option():
    env = WinOptionEnv(SMALL_TASK, mode="fast", config=QUICK)
    _, info = env.reset(seed=0, options={"reveal_target": True, "option_actions": 3})
    assert info["target_xy_m"] == env.sim.target_xy
    _, _, _, _, info = env.step((WAYPOINT, np.asarray(info["target_xy_m"])))
    assert len(info["low_level_actions"]) <= 3 and info["target_xy_m"] == env.sim.target_xy
    _, info = env.reset(seed=0)
    assert "target_xy_m" not in info  # options hold for one episode
    for bad in ({"reveal": True}, {"option_actions": 0}, {"option_actions": 2.5}):
        with pytest.raises(ValueError):
            env.reset(seed=0, options=bad)
    with pytest.raises(ValueError, match="two finite coordinates"):
        env.step((WAYPOINT, np.array([np.nan, 1.0])))


def test_waypoint_to_wall_stops_an_angles_waypoint_at_the_wall_and_only_when_asked():
    plan = box_room(121, 61)  # 6 m × 3 m; the east wall's inner face at x 5.925 m
    env = WinOptionEnv(corridor_task(plan, Pose(4.5, -1.5, 0.0), (1.0, -1.5)), mode="fast", plan=plan, config=QUICK)
    east, west = (int(np.flatnonzero(WAYPOINT_ANGLES_DEG == a)[0]) for a in (0.0, 180.0))
    env.reset(seed=0)
    x0, y0 = env.sim.pose_estimate.x_m, env.sim.pose_estimate.y_m
    assert env.waypoint(0.0) == pytest.approx((x0 + 2.5, y0))  # the paper's waypoint: 2.5 m, wall or not
    env.reset(seed=0, options={"waypoint_to_wall": True})
    free_m = env.sim.clearance_m(0.0, max_m=2.5)
    assert 1.0 < free_m < 1.45  # the robot's disc stops 0.1 m short of the face
    assert env.waypoint(0.0) == pytest.approx((x0 + free_m, y0))
    assert env.waypoint(180.0) == pytest.approx((x0 - 2.5, y0))  # an open run keeps the whole step
    *_, info = env.step((0, east))
    assert info["waypoint_xy_m"][0] < 5.925
    env.reset(seed=0)
    *_, info = env.step((0, west))  # options hold for one episode
    assert info["waypoint_xy_m"][0] == pytest.approx(x0 - 2.5, abs=0.01)
    near = WinOptionEnv(corridor_task(plan, Pose(5.5, -1.5, 0.0), (1.0, -1.5)), mode="fast", plan=plan, config=QUICK)
    near.reset(seed=0, options={"waypoint_to_wall": True})
    assert near.sim.clearance_m(0.0) < 0.5  # no step left: the whole waypoint, for the planner to drive round
    assert near.waypoint(0.0)[0] == pytest.approx(near.sim.pose_estimate.x_m + 2.5)
    with pytest.raises(ValueError, match="low-level environment has none"):
        WinLowLevelEnv(corridor_task(plan, Pose(4.5, -1.5, 0.0), (1.0, -1.5)), mode="fast", plan=plan,
                       config=QUICK).reset(seed=0, options={"waypoint_to_wall": True})


def test_the_detector_sees_a_target_in_view_and_places_it():
    plan = box_room(121, 61)
    env = WinOptionEnv(corridor_task(plan, Pose(1.0, -1.5, 0.0), (4.0, -1.0)), mode="fast", plan=plan, config=QUICK)
    seen = [env.reset(seed=s)[1]["detection"] for s in range(40)]
    hits = [d for d in seen if d is not None]
    assert 25 <= len(hits) < 40  # in view and in range; missed about one look in ten
    assert hits[0] == pytest.approx((3.0, 0.5))  # forward, left of the camera, m
    behind = WinOptionEnv(corridor_task(plan, Pose(1.0, -1.5, 180.0), (4.0, -1.0)), mode="fast", plan=plan,
                          config=QUICK)
    assert all(behind.reset(seed=s)[1]["detection"] is None for s in range(10))


def test_the_mode_has_one_source():
    from piprl.navigation.envs import WinWaypointEnv

    assert WinWaypointEnv("U1", config=world_settings("quick", mode="fast")).sim.config.mode == "fast"  # the config's
    assert WinWaypointEnv("U1", mode="fast", config=world_settings("quick", horizon=50)).sim.config.horizon == 50
    assert WinWaypointEnv("U1").sim.config.mode == "full"


def test_fast_mode_can_hear_what_full_mode_measures():
    """``fast_readings="measured"``: one beam-sweep reading per receiver, the classifier's link state, the same
    in every episode of the task; ``"exact"`` (the default) hears the radio map's paths and the true state."""
    from piprl.navigation.simulator import SimConfig, WinSimulator
    from piprl.navigation.tasks import task_by_id

    task = task_by_id(SMALL_TASK)
    exact = WinSimulator(task, world_settings("quick", mode="fast"))
    measured = WinSimulator(task, world_settings("quick", mode="fast", fast_readings="measured"))
    again = WinSimulator(task, world_settings("quick", mode="fast", fast_readings="measured"))
    rm = measured.radio_map
    wrong = 0
    for k, (x_m, y_m) in enumerate(rm.paths.rx_xy_m[::97][:40]):
        pose = Pose(float(x_m), float(y_m), 0.0)
        for sim, seed in ((exact, k), (measured, k), (again, k + 1000)):  # other episode seeds, same readings
            sim.reset(np.random.default_rng(seed))
            sim.robot.pose = pose
        feats_x, est_x, state_x = exact.sense()
        feats, est, state = measured.sense()
        feats_again, est_again, state_again = again.sense()
        assert state_x == rm.link_state_at(x_m, y_m)
        assert state == measured.classifier.predict(est, measured.config.link_state_bias) == state_again
        np.testing.assert_array_equal(feats, feats_again)
        np.testing.assert_array_equal(est.aoa_deg, est_again.aoa_deg)
        assert feats[16] == state and feats_x[16] == state_x
        wrong += state != state_x
        if np.isfinite(est_x.snr_db[0]):
            assert not np.array_equal(est.snr_db, est_x.snr_db)  # estimated paths, not the radio map's
    assert 0 < wrong < 40  # the estimator errs on some receivers, as it does in full mode
    with pytest.raises(ValueError, match="fast_readings"):
        SimConfig(fast_readings="true")


def test_the_link_state_bias_reaches_full_modes_estimate():
    from piprl.navigation.simulator import SimConfig, WinSimulator
    from piprl.navigation.tasks import task_by_id

    task = task_by_id(SMALL_TASK)
    sims = {b: WinSimulator(task, world_settings("quick", link_state_bias=b)) for b in (0.0, 50.0)}
    rm = sims[0.0].radio_map
    states = {b: [] for b in sims}
    for k, (x_m, y_m) in enumerate(rm.paths.rx_xy_m[rm.link_state == 3][::41][:30]):
        for b, sim in sims.items():
            sim.reset(np.random.default_rng(k))
            sim.robot.pose = Pose(float(x_m), float(y_m), 0.0)
            feats, est, state = sim.sense()
            assert feats[16] == state == sim.classifier.predict(est, b)
            states[b].append(state)
    assert 3 in states[0.0] and 3 not in states[50.0]
    # the oracle never reads the estimate, so its episodes serve evaluations under any bias (--oracle-from)
    from piprl.agents.baselines import OracleAgent

    runs = [run_episode(WinOptionEnv(task, config=world_settings("quick", link_state_bias=b)), OracleAgent(), seed=3)
            for b in (0.0, 50.0)]
    assert runs[0].actions == runs[1].actions and runs[0].success
    assert all(k in OracleAgent.ignores_settings for k in ("classifier", "link_state_bias"))
    for bad in (float("nan"), float("inf"), True, "1"):
        with pytest.raises(ValueError, match="link_state_bias"):
            SimConfig(link_state_bias=bad)

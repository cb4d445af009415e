"""Moving obstacles and the per-frame cloud stream; scenario presets."""
import numpy as np
import pytest

from demos_ros.core.world import dynamic as dyn
from demos_ros.core.world.planner import Planner
from demos_ros.core.world.scenarios import SCENARIOS, ScenarioError, build_scenario

RATE = 30.0


def test_trajectory_moves_at_speed_and_stops_at_the_end():
    tr = dyn.Trajectory(np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0]]), speed=2.0, start_time=1.0)
    pos, yaw, s = tr.pose_at([0.0, 1.0, 2.0, 3.5, 10.0])
    assert np.allclose(pos, [[0, 0], [0, 0], [2, 0], [4, 1], [4, 3]])
    assert np.allclose(yaw[2], 0.0) and np.allclose(yaw[3], np.pi / 2)
    assert tr.length == pytest.approx(7.0) and tr.duration == pytest.approx(3.5)
    looped = dyn.Trajectory(tr.waypoints, speed=2.0, loop=True)
    assert np.allclose(looped.pose_at([4.0])[0], [[1.0, 0.0]])      # 8 m = one 7 m lap + 1 m
    with pytest.raises(dyn.TrajectoryError):
        dyn.Trajectory(np.array([[0, 0], [1, 0]]), speed=0.0)


def test_cloud_moves_the_obstacle_by_speed_times_dt_per_frame():
    rng = np.random.default_rng(0)
    speed = 2.0
    heading = np.array([1.0, 1.0]) / np.sqrt(2)
    tr = dyn.Trajectory(np.array([[0.0, 0.0], 20.0 * heading]), speed=speed)
    fork = dyn.forklift("fork", tr, 300.0, rng)
    static = (rng.random((5000, 3)) + [0, 0, 5]).astype(np.float32)
    ds = dyn.DynamicScene(static, [fork], RATE)
    M = fork.frames.shape[1]
    for k in (3, 30, 100):
        a, b = ds.frame(k), ds.frame(k + 1)
        assert a.dtype == np.float32 and a.shape == (len(static) + M, 3)
        assert np.array_equal(a[:len(static)], static), "static part unchanged"
        step = (b - a)[len(static):]
        assert np.allclose(step[:, :2], speed / RATE * heading, atol=1e-4)
        assert np.allclose(step[:, 2], 0.0, atol=1e-5)
    # the forklift is oriented along its path: its mast (front) leads
    pts = fork.points_at(1.0)
    centre, _, _ = fork.pose_at(1.0)
    along = (pts[:, :2] - centre) @ heading
    assert along.max() > 1.5 and along.min() > -1.3


def test_obstacle_only_in_its_active_interval_and_stream():
    rng = np.random.default_rng(1)
    stand = dyn.Trajectory(np.array([[1.0, 2.0]]), yaw=0.5)
    blocker = dyn.person("p", stand, dyn.CapsulePerson(density=200.0), rng, active=(1.0, 3.0))
    static = np.zeros((100, 3), np.float32)
    ds = dyn.DynamicScene(static, [blocker], RATE)
    assert len(ds.cloud_at(0.5)) == 100
    assert len(ds.cloud_at(2.0)) == 100 + blocker.frames.shape[1]
    assert len(ds.cloud_at(3.0)) == 100
    frames = list(ds.stream(1.0))
    assert len(frames) == 30 and frames[1][0] == pytest.approx(1 / 30)
    p = ds.cloud_at(2.0)[100:]
    assert np.linalg.norm(p[:, :2].mean(0) - [1.0, 2.0]) < 0.1 and p[:, 2].max() == pytest.approx(1.73, abs=0.05)


def test_capsule_person_swings_its_legs_with_distance():
    rng = np.random.default_rng(2)
    sampler = dyn.CapsulePerson(poses=16, stride=1.3)
    frames, stride = sampler.frames(rng)
    assert frames.dtype == np.float32 and frames.shape[0] == 16
    feet = frames[:, :, 2] < 0.15
    foot_x = np.array([np.ptp(frames[k, feet[k], 0]) for k in range(16)])     # foot spread along x
    assert foot_x.max() > 0.5 and foot_x[0] < 0.2
    p = dyn.person("p", dyn.Trajectory(np.array([[0, 0], [10, 0]]), 1.3), sampler, rng)
    a, b = p.points_at(0.25), p.points_at(0.25 + 1.3 / 2 / 1.3)            # half a cycle later
    assert not np.allclose(a - a.mean(0), b - b.mean(0))                   # a different pose


def test_body_model_person_is_a_standing_human_sized_cloud():
    rng = np.random.default_rng(3)
    frames, stride = dyn.BodyModelPerson(poses=4, density=300.0).frames(rng)
    assert frames.shape[0] == 4 and frames.dtype == np.float32
    z = frames[0, :, 2]
    assert abs(z.min()) < 0.03 and 1.5 < z.max() < 1.95
    assert np.ptp(frames[0, :, 1]) < 1.0, "arms lowered from the T-pose"
    assert not np.allclose(frames[0], frames[2])


@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_scenario_presets_build(name):
    kwargs = {"person": "capsule"} if name in ("person_crossing", "two_people_towards", "doorway_blocked") else {}
    sc = build_scenario(name, 0, **kwargs)
    planner = Planner.from_scene(sc.scene)
    assert planner.is_free(np.array([sc.start[:2], sc.goal[:2]])).all()
    assert sc.reference_path is not None and sc.duration > sc.reference_path.length / sc.body_speed
    static = np.zeros((10, 3), np.float32)
    ds = sc.dynamic(static)
    cloud = ds.cloud_at(1.0)
    assert cloud.dtype == np.float32 and cloud.shape[1] == 3
    if name == "goal_moved":
        assert sc.goal_change is not None
        assert sc.goal_at(sc.goal_change.time - 0.01) == sc.goal
        assert sc.goal_at(sc.goal_change.time) == sc.goal_change.goal != sc.goal
        return
    assert sc.obstacles
    if name in ("person_crossing", "forklift_across"):
        # the obstacle is at the body path's midpoint when the body gets there
        path = sc.reference_path
        t_meet = 0.5 * path.length / sc.body_speed
        pos, _, _ = sc.obstacles[0].pose_at(t_meet)
        mids = path.points[np.argmin(np.abs(np.cumsum(np.r_[0, np.linalg.norm(np.diff(path.points, axis=0), axis=1)]) - path.length / 2))]
        assert np.linalg.norm(pos - mids) < 0.6
    if name == "doorway_blocked":
        ob = sc.obstacles[0]
        t0, t1 = ob.active
        assert 2.0 <= t1 - t0 <= 6.0
        door = np.asarray(sc.scene.doors[0].center)
        assert np.linalg.norm(ob.points_at(t0)[:, :2].mean(0) - door) < 0.15
        assert len(ds.cloud_at(0.5 * (t0 + t1))) > len(ds.cloud_at(t1 + 0.1))
    if name == "two_people_towards":
        p0, _, _ = sc.obstacles[0].pose_at(0.0)
        assert np.linalg.norm(p0 - np.asarray(sc.goal[:2])) < 1.0


def test_unknown_scenario_is_rejected():
    with pytest.raises(ValueError, match="unknown scenario"):
        build_scenario("alien_invasion")
    assert issubclass(ScenarioError, RuntimeError)

"""Moving obstacles and the per-frame cloud stream; walking people; scenario presets."""
import numpy as np
import pytest
import torch

from demos_ros.core import polyline
from demos_ros.core.body.model import BodyModel, BodyModelConfig
from demos_ros.core.procedural.pedestrian import PedestrianError, Pedestrians
from demos_ros.core.world import dynamic as dyn
from demos_ros.core.world.planner import Planner
from demos_ros.core.world.scenarios import SCENARIOS, WITH_PEOPLE, ScenarioError, build_scenario

torch.set_num_threads(1)
RATE = 30.0


@pytest.fixture(scope="module")
def people():
    return Pedestrians(BodyModel.from_config(BodyModelConfig()), density=300.0)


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
    M = len(fork.points_at(0.0))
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


class _Post:
    """A stand-in surface: a 1 m post of fixed points over the trajectory's start."""

    def __init__(self, trajectory, rng):
        self.points = np.column_stack([np.zeros((10, 2)), np.linspace(0.0, 1.0, 10)]).astype(np.float32)
        self.points[:, :2] += trajectory.waypoints[0]

    def points_at(self, t):
        return self.points.copy()


def test_obstacle_only_in_its_active_interval_and_stream():
    stand = dyn.Trajectory(np.array([[1.0, 2.0]]), yaw=0.5)
    blocker = dyn.person("p", stand, _Post, np.random.default_rng(1), active=(1.0, 3.0))
    static = np.zeros((100, 3), np.float32)
    ds = dyn.DynamicScene(static, [blocker], RATE)
    assert len(ds.cloud_at(0.5)) == 100
    np.testing.assert_array_equal(ds.cloud_at(2.0)[100:], blocker.points_at(2.0))
    assert len(ds.cloud_at(3.0)) == 100
    frames = list(ds.stream(1.0))
    assert len(frames) == 30 and frames[1][0] == pytest.approx(1 / 30)


# ---------------------------------------------------------------- walking people
WALK = dyn.Trajectory(np.array([[0.0, 0.0], [3.0, 0.0], [6.0, 1.0]]), speed=1.2, start_time=1.0, z=0.1)


@pytest.fixture(scope="module")
def walker(people):
    return people(WALK, np.random.default_rng(4))


def _times(rate=RATE):
    return np.arange(0.0, 9.0, 1.0 / rate)


def test_walking_person_follows_its_trajectory(walker):
    mid = 1.0 + 0.5 * WALK.length / WALK.speed
    for t, where in ((0.0, WALK.waypoints[0]), (mid, WALK.pose_at(mid)[0][0]), (20.0, WALK.waypoints[-1])):
        c = walker.points_at(t)[:, :2].mean(0)
        assert np.linalg.norm(c - where) < 0.25, (t, c, where)
    # on its way: never far from the path, and moving forward
    c = np.array([walker.points_at(t)[:, :2].mean(0) for t in _times()])      # (T, 2)
    ahead = np.array([np.linalg.norm(c[k] - c[0]) for k in range(len(c))])
    assert np.all(np.diff(ahead) > -0.02) and ahead[-1] > 5.5
    dense = polyline.resample(WALK.waypoints, 0.01)                           # (D, 2) the path
    d = np.linalg.norm(c[:, None] - dense[None], axis=-1).min(1)              # (T,) off the path
    assert d.max() < 0.15


def test_walking_person_has_a_human_body_on_the_floor(walker):
    for t in _times(3.0):
        q = walker.points_at(t)
        assert q.dtype == np.float32 and q.shape == walker.points_at(0.0).shape
        assert q[:, 2].min() > WALK.z - 0.01, f"points below the floor at t={t:.2f}"
        assert q[:, 2].min() < WALK.z + 0.03, f"the body floats at t={t:.2f}"
        assert 1.5 < q[:, 2].max() - WALK.z < 2.0
        yaw = WALK.pose_at(t)[1][0]
        across = q[:, :2] @ np.array([-np.sin(yaw), np.cos(yaw)])
        assert np.ptp(across) < 0.9, "arms down, not a T-pose"


def test_walking_person_alternates_its_feet(walker):
    """On the first, straight stretch (along +x) the foot in front alternates step by step."""
    lead = []
    for t in np.arange(1.0, 3.2, 1.0 / RATE):
        q = walker.points_at(t)
        feet = q[q[:, 2] < WALK.z + 0.3]                                     # feet and shins
        centre = q[:, 1].mean()
        left, right = feet[feet[:, 1] > centre], feet[feet[:, 1] <= centre]
        lead.append(left[:, 0].max() - right[:, 0].max())
    lead = np.array(lead)
    big = lead[np.abs(lead) > 0.15]                                           # clearly one foot ahead
    assert (big > 0).any() and (big < 0).any()
    assert np.count_nonzero(np.diff(np.sign(big))) >= 2, "left, right, left ... in front"


def test_walking_person_is_deterministic_and_cheap_per_frame(people, walker):
    again = people(WALK, np.random.default_rng(4))
    np.testing.assert_array_equal(again.points, walker.points)
    assert walker.points.dtype == np.float32                                  # precomputed frames
    k = round((2.0 - walker.t0) * RATE)                                       # a 30 Hz stream meets stored frames
    np.testing.assert_array_equal(walker.points_at(2.0), walker.points[k])
    half = walker.points_at(2.0 + 0.5 / RATE)
    np.testing.assert_allclose(half, 0.5 * (walker.points[k] + walker.points[k + 1]), atol=1e-5)


def test_standing_person_faces_its_yaw(people):
    stand = dyn.Trajectory(np.array([[1.0, 2.0]]), yaw=np.pi / 2, z=0.0)
    p = people(stand, np.random.default_rng(0))
    a, b = p.points_at(0.0), p.points_at(5.0)
    np.testing.assert_array_equal(a, b)
    assert np.linalg.norm(a[:, :2].mean(0) - [1.0, 2.0]) < 0.15
    assert np.ptp(a[:, 1]) < 0.6 < np.ptp(a[:, 0]) + 0.4                      # shoulders across x
    with pytest.raises(PedestrianError, match="loop"):
        people(dyn.Trajectory(WALK.waypoints, 1.0, loop=True), np.random.default_rng(0))


# ---------------------------------------------------------------- scenarios
@pytest.mark.parametrize("name", sorted(SCENARIOS))
def test_scenario_presets_build(name, people):
    sc = build_scenario(name, 0, people=people)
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
    path = sc.reference_path
    t_meet = 0.5 * path.length / sc.body_speed
    mid = path.points[np.argmin(np.abs(np.r_[0, np.cumsum(np.linalg.norm(np.diff(path.points, axis=0), axis=1))]
                                       - path.length / 2))]
    if name in ("person_crossing", "forklift_across"):
        # the obstacle is at the body path's midpoint when the body gets there
        pos, _, _ = sc.obstacles[0].pose_at(t_meet)
        assert np.linalg.norm(pos - mid) < 0.6
        body = sc.obstacles[0].points_at(t_meet)[:, :2].mean(0)              # the points, not only the plan
        assert np.linalg.norm(body - mid) < 0.8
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
        # the walk sets off a little before the trajectory (it is timed to pass the middle with it)
        assert np.linalg.norm(sc.obstacles[0].points_at(0.0)[:, :2].mean(0) - p0) < 0.5
    if name in WITH_PEOPLE:
        again = build_scenario(name, 0, people=people)                       # same seed, same stream
        for t in (0.0, t_meet, sc.duration):
            np.testing.assert_array_equal(again.dynamic(static).cloud_at(t), ds.cloud_at(t))


def test_unknown_scenario_names_the_known_ones():
    with pytest.raises(ScenarioError, match="unknown scenario 'alien_invasion'") as err:
        build_scenario("alien_invasion")
    for name in SCENARIOS:
        assert name in str(err.value)


def test_a_preset_with_people_needs_a_people_factory():
    with pytest.raises(ScenarioError, match="people"):
        build_scenario("person_crossing", 0)

"""The DEMOS loop and its baselines (`demos_ros.core.synthesis.synthesiser`), with tiny untrained networks.

What these tests hold is the loop's contract, whatever the weights: shapes and determinism,
the baselines' definitions, goal checks reported instead of walked into, divergence held, the upright correction.
"""
import dataclasses

import numpy as np
import pytest

from demos_ros.core.body.model import BodyModel
from demos_ros.core.synthesis.config import SynthesisConfig
from demos_ros.core.synthesis.foot_lock import FootLockConfig
from demos_ros.core.synthesis.grounding import GroundingConfig
from demos_ros.core.synthesis.synthesiser import GoalStatus, SynthesisError, Synthesiser
from nets_samples import tiny_networks
from synthesis_scenes import BOX, furnished_cloud

UNGROUNDED = SynthesisConfig(grounding=GroundingConfig(enabled=False),   # the baselines as the paper has them
                             foot_lock=FootLockConfig(enabled=False))
START = (-1.5, 0.0, 0.0)          # x, y, yaw on the furnished floor, BOX ahead at x 0.4..1.0


@pytest.fixture(scope="module")
def parts():
    nets = tiny_networks()
    return nets, BodyModel.from_config(), furnished_cloud()


def _run(parts, method="demos", seed=0, ticks=12, goal=(2.0, -1.0), starts=(START,), cfg=SynthesisConfig()):
    nets, body, cloud = parts
    s = Synthesiser(nets, body, cfg, method=method, seed=seed)
    s.reset(np.asarray(starts), cloud)
    reasons = s.set_goal([goal] * len(starts)) if goal is not None else None
    return s, reasons, [s.step() for _ in range(ticks)]


def test_every_tick_gives_a_full_finite_body_for_every_body(parts):
    s, reasons, frames = _run(parts, starts=(START, (-0.8, 2.4, 0.5)))
    assert reasons == ["", ""]
    f = frames[-1]
    assert f.t.shape == (2, 3) and f.joints.shape == (2, 55, 3) and f.body_pose.shape == (2, 21, 3)
    assert f.latent.shape == (2, 32) and f.hand.shape == (2, 24) and f.state.shape == (2,)
    for name in ("t", "r6", "joints", "body_pose", "phase"):
        assert np.isfinite(getattr(f, name)).all(), name
    assert s.latent.t.shape == (2, 60, 3) and s.hypothesis.t.shape == (2, 60, 3)
    assert [fr.tick for fr in frames] == list(range(12))
    assert set(f.timings) == {"scene", "perception", "networks", "blending", "astar"}


def test_the_same_seed_gives_the_same_motion_and_another_seed_another(parts):
    a = _run(parts, seed=3)[2]
    b = _run(parts, seed=3)[2]
    c = _run(parts, seed=4)[2]
    assert all(np.array_equal(x.t, y.t) and np.array_equal(x.latent, y.latent) for x, y in zip(a, b))
    assert not np.allclose(a[-1].latent, c[-1].latent)


def test_concat_executes_one_hypothesis_frame_by_frame(parts):
    s, _, frames = _run(parts, method="concat", ticks=5, cfg=UNGROUNDED)
    hyp = s.hypothesis                                    # made at tick 0, not since
    for k, f in enumerate(frames):
        assert np.allclose(f.t[0], hyp.t[0, k]) and np.allclose(f.latent[0], hyp.pose[0, k, :32])


def test_iterative_executes_the_first_frame_of_each_new_hypothesis(parts):
    s, _, frames = _run(parts, method="iterative", ticks=3, cfg=UNGROUNDED)
    f = frames[-1]
    assert np.allclose(f.t[0], s.hypothesis.t[0, 0]) and np.allclose(f.latent[0], s.hypothesis.pose[0, 0, :32])


def test_demos_blends_the_buffer_with_each_hypothesis(parts):
    s, _, frames = _run(parts, ticks=4)
    # the last frame of the buffer is the hypothesis' (α^ν = 0 there) up to the rigid route correction
    d_buf = np.linalg.norm(np.diff(s.latent.t[0, :, :2], axis=0), axis=-1)
    d_hyp = np.linalg.norm(np.diff(s.hypothesis.t[0, :, :2], axis=0), axis=-1)
    assert np.allclose(d_buf[-1], d_hyp[-1], atol=1e-6)


def test_a_goal_inside_an_obstacle_or_at_nan_is_refused_and_reported(parts):
    box_centre = ((BOX[0][0] + BOX[1][0]) / 2, (BOX[0][1] + BOX[1][1]) / 2)
    s, reasons, frames = _run(parts, goal=box_centre, ticks=1)
    assert reasons[0] and s._goal_status[0] == GoalStatus.REFUSED
    assert any("goal refused" in e for e in frames[0].events)
    assert s.set_goal([(np.nan, 1.0)])[0]


def test_without_a_goal_goalnet_samples_one_on_walkable_floor(parts):
    s, _, frames = _run(parts, goal=None, ticks=1)
    assert frames[0].goal_status[0] == GoalStatus.ACTIVE
    assert any("sampled goal" in e for e in frames[0].events)
    g = frames[0].goal_t[0]
    assert np.isfinite(g).all() and s.graph.class_at(g[None, :2])[0] in (1, 2, 3)   # FLOOR, SEAT or BED


def test_a_body_no_goal_can_be_sampled_for_tries_again_every_replan_period_not_every_tick(parts):
    nets, body, cloud = parts
    cfg = dataclasses.replace(SynthesisConfig(), loop=dataclasses.replace(SynthesisConfig().loop, replan_every=5))
    s = Synthesiser(nets, body, cfg)
    s.reset(np.array([START, (9.0, 9.0, 0.0)]), cloud)          # body 1 far outside the scanned floor
    s.set_goal([(2.0, -1.0), None])
    tries = []
    for k in range(16):
        f = s.step()
        tries += [k for e in f.events if e.startswith("body 1: no goal could be sampled")]
        assert f.goal_status[1] == GoalStatus.NONE
    assert tries == [0, 5, 10, 15]
    s.set_goal([None], bodies=[1])                                # asked again: sampled at the next tick
    assert any(e.startswith("body 1: no goal could be sampled") for e in s.step().events)


def test_calls_out_of_order_and_bad_input_are_clear_errors(parts):
    nets, body, cloud = parts
    s = Synthesiser(nets, body, SynthesisConfig())
    with pytest.raises(SynthesisError, match="reset"):
        s.step()
    with pytest.raises(SynthesisError, match="method"):
        Synthesiser(nets, body, SynthesisConfig(), method="teleport")
    with pytest.raises(SynthesisError, match="starts"):
        s.reset(np.array([[0.0, np.nan, 0.0]]), cloud)
    s.reset(np.asarray([START]), cloud)
    with pytest.raises(SynthesisError, match="cloud"):
        s.update_scene(np.zeros((0, 3)))
    with pytest.raises(SynthesisError, match="2 goals"):
        s.set_goal([(1.0, 1.0), (2.0, 2.0)])


def test_a_diverging_body_holds_its_last_frame_and_says_so(parts):
    nets, body, cloud = parts
    s = Synthesiser(nets, body, SynthesisConfig(), seed=0)
    s.reset(np.asarray([START]), cloud)
    s.set_goal([(2.0, -1.0)])
    before = s.step()
    far = dataclasses.replace(s.latent, t=s.latent.t + np.array([1e6, 0.0, 0.0]))   # as if the networks blew up
    held = s._hold_diverged(far, s._current())
    assert np.allclose(held.t, s.latent.t) and any("diverged" in e for e in s._events)
    assert np.isfinite(before.t).all()


def test_the_full_upright_correction_leaves_standing_and_walking_frames_upright(parts):
    from demos_ros.core import rotations
    cfg = SynthesisConfig(grounding=GroundingConfig(upright_kappa=1.0))
    _, _, frames = _run(parts, ticks=20, cfg=cfg)
    up = np.stack([np.asarray(rotations.rot6d_to_matrix(f.r6))[0, :, 2] for f in frames])     # (20, 3)
    feet = np.array([f.state[0] in (0, 1) for f in frames])                                    # idle or walking
    assert feet.any() and np.allclose(up[feet], [0.0, 0.0, 1.0], atol=1e-6)


def test_hypothesis_every_n_ticks_executes_the_buffer_in_between(parts):
    cfg = dataclasses.replace(UNGROUNDED, loop=dataclasses.replace(UNGROUNDED.loop, hypothesis_every=3),
                              no_skating=dataclasses.replace(UNGROUNDED.no_skating, kappa=0.0))
    nets, body, cloud = parts
    s = Synthesiser(nets, body, cfg, seed=0)
    s.reset(np.asarray([START]), cloud)
    s.set_goal([(2.0, -1.0)])
    hyps, plans = [], []
    for _ in range(7):
        f = s.step()
        hyps.append(s.hypothesis)
        plans.append(f.plan_t[0])
    new = [k for k in range(7) if k == 0 or hyps[k] is not hyps[k - 1]]
    assert new == [0, 3, 6]                                        # the networks ran every third tick
    for k in (1, 2, 4, 5):                                         # in between: the buffer's next frame (the
        np.testing.assert_allclose(plans[k][0], plans[k - 1][1])   # route correction turns the rest about it)
    with pytest.raises(ValueError, match="hypothesis_every"):
        SynthesisConfig.from_config(loop={"hypothesis_every": 0})


def test_prefetched_inputs_move_the_perception_to_the_tick_before_and_change_no_motion(parts, monkeypatch):
    import demos_ros.core.synthesis.synthesiser as synthesiser_module
    nets, body, cloud = parts
    runs, real = {}, synthesiser_module.tick_inputs
    for prefetch in (False, True):
        cfg = SynthesisConfig()
        cfg = dataclasses.replace(cfg, loop=dataclasses.replace(cfg.loop, hypothesis_every=4, prefetch_inputs=prefetch))
        s = Synthesiser(nets, body, cfg, seed=0)
        s.reset(np.asarray([START]), cloud)
        s.set_goal([(2.0, -1.0)])
        calls = []
        monkeypatch.setattr(synthesiser_module, "tick_inputs",
                            lambda *a, **k: calls.append(s._tick) or real(*a, **k))
        frames = []
        for k in range(14):
            if k == 8:
                s.update_scene(cloud + np.float32(0.001))         # a new scene before the hypothesis of tick 8
            if k == 10:
                s.set_goal([(0.0, 1.8)])                          # a new goal: hypothesised at once, at tick 10
            frames.append(s.step())
        runs[prefetch] = frames, calls
    for a, b in zip(runs[False][0], runs[True][0]):              # the same motion, to the bit
        np.testing.assert_array_equal(a.joints, b.joints)
        np.testing.assert_array_equal(a.body_pose, b.body_pose)
        assert a.events == b.events
    assert runs[False][1] == [0, 4, 8, 10]                        # perception on each hypothesis tick
    # with prefetching: at tick 3 for 4, at 7 for 8 but made on the scene replaced before 8 (so 8 computes its own),
    # the new goal's tick 10 computes its own (not foreseen), 13 for 14; tick 0 has no tick before it
    assert runs[True][1] == [0, 3, 7, 8, 10, 13]
    monkeypatch.undo()


def test_a_goal_refused_behind_a_closed_door_is_accepted_once_the_door_opens(parts):
    from synthesis_scenes import wall_cloud
    nets, body, _ = parts
    s = Synthesiser(nets, body, UNGROUNDED, seed=0)
    s.reset(np.asarray([(-1.5, 0.0, 0.0)]), wall_cloud(door=False))
    assert s.set_goal([(1.5, 0.0)])[0]                                  # the wall cuts the way: refused
    assert s.step().goal_status[0] == GoalStatus.REFUSED
    s.update_scene(wall_cloud(door=True))                               # the doorway is free now
    f = s.step()
    assert f.goal_status[0] == GoalStatus.ACTIVE and np.allclose(f.goal_t[0, :2], (1.5, 0.0), atol=0.2)
    assert any("reachable now" in e for e in f.events)
    off = dataclasses.replace(UNGROUNDED, loop=dataclasses.replace(UNGROUNDED.loop, retry_refused=False))
    s = Synthesiser(nets, body, off, seed=0)
    s.reset(np.asarray([(-1.5, 0.0, 0.0)]), wall_cloud(door=False))
    s.set_goal([(1.5, 0.0)])
    s.update_scene(wall_cloud(door=True))
    assert s.step().goal_status[0] == GoalStatus.REFUSED


def _spy_goals(s):
    """Record the goal positions the networks are given at each new hypothesis."""
    seen, hypothesise = [], s._hypothesise

    def spy(cur, goal_t, goal_r, timings):
        seen.append(np.array(goal_t))
        return hypothesise(cur, goal_t, goal_r, timings)
    s._hypothesise = spy
    return seen


def test_the_networks_see_a_near_floor_goal_ahead_while_the_check_uses_the_goal(parts):
    nets, body, cloud = parts
    cfg = dataclasses.replace(UNGROUNDED, goal=dataclasses.replace(UNGROUNDED.goal, approach_distance=1.5))
    s = Synthesiser(nets, body, cfg, seed=0)
    s.reset(np.asarray([START]), cloud)
    assert s.set_goal([(-1.5, -0.8)]) == [""]                       # 0.8 m to the right of the start
    seen = _spy_goals(s)
    f = s.step()
    np.testing.assert_allclose(f.goal_t[0, :2], (-1.5, -0.8))       # the goal itself is reported and checked
    np.testing.assert_allclose(seen[0][0, :2], (-1.5, -1.5), atol=1e-6)   # shown 1.5 m from the body, on the line
    off = dataclasses.replace(cfg, goal=dataclasses.replace(cfg.goal, approach_distance=0.0))
    s = Synthesiser(nets, body, off, seed=0)
    s.reset(np.asarray([START]), cloud)
    s.set_goal([(-1.5, -0.8)])
    seen = _spy_goals(s)
    s.step()
    np.testing.assert_allclose(seen[0][0, :2], (-1.5, -0.8))       # 0: the goal itself


def test_a_reached_goal_gives_a_new_hypothesis_towards_the_goal_itself(parts):
    nets, body, cloud = parts
    cfg = dataclasses.replace(UNGROUNDED, loop=dataclasses.replace(UNGROUNDED.loop, hypothesis_every=50))
    s = Synthesiser(nets, body, cfg, seed=0)
    s.reset(np.asarray([START]), cloud)
    s.set_goal([(-1.5, -0.2)])                                      # within the tolerance of the start
    seen = _spy_goals(s)
    f0 = s.step()
    assert f0.goal_status[0] == GoalStatus.REACHED and any("goal reached" in e for e in f0.events)
    s.step()
    assert len(seen) == 2                                           # not the held buffer of 50 ticks
    np.testing.assert_allclose(seen[1][0, :2], (-1.5, -0.2))        # no longer moved ahead


def test_a_cut_way_to_an_accepted_goal_routes_to_the_nearest_reachable_point_and_keeps_the_goal(parts):
    from synthesis_scenes import wall_cloud
    nets, body, _ = parts
    s = Synthesiser(nets, body, UNGROUNDED, seed=0)
    s.reset(np.asarray([(-1.5, 0.0, 0.0)]), wall_cloud(door=True))
    assert not s.set_goal([(1.5, 0.0)])[0]
    s.step()
    s.update_scene(wall_cloud(door=False))                              # someone closes the door
    f = s.step()
    assert f.goal_status[0] == GoalStatus.ACTIVE and np.allclose(f.goal_t[0, :2], (1.5, 0.0), atol=0.2)
    assert any("way to the goal is cut" in e for e in f.events)
    assert s._routes[0] is not None and s._routes[0][-1, 0] < -0.2          # it ends before the wall
    s.update_scene(wall_cloud(door=True))
    s.step()
    np.testing.assert_allclose(s._routes[0][-1], (1.5, 0.0), atol=0.11)     # the door is open again

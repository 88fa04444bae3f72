"""Planner and generator core (L8): goal checks, straight lines and retreat via points checked
by IK, timing from the commanded state without jumps, the endpoint trajectory. References:
forward kinematics (pinocchio), finite differences, the limits, and the JTC-like executor
that samples the published points as the joint controller does.
"""

import numpy as np
import pytest

from robolab_ros import rotations
from robolab_ros.robots import IIWA_JOINTS, IIWA_READY
from robolab_ros.trajectories.execution import (RawTrajectory, TrajectoryExecutor,
                                                validate_trajectory)
from robolab_ros.trajectories.generation import (PROFILES, GeneratorLimits,
                                                 TrajectoryGenerator, endpoint_motion,
                                                 from_moving_state)
from robolab_ros.trajectories.limits import JointLimits, check_limits
from robolab_ros.trajectories.planning import (PlanRejected, check_joint_goal, check_line,
                                               check_pose, ik_waypoints, joint_path_waypoints,
                                               plan_cartesian, plan_joint_space,
                                               retreat_via_candidates)

READY = np.array(IIWA_READY)
GOAL = np.array([0.4, 0.3, -0.3, -1.0, 0.3, 1.0, 0.5])
GOAL2 = np.array([-0.4, 0.5, 0.3, -1.5, 0.0, 0.5, -0.5])
V, A, JK = 1.0, 2.0, 10.0
TICK = 0.002


def limits():
    return GeneratorLimits(np.full(7, V), np.full(7, A), np.full(7, JK))


def shifted(T, dp):
    out = T.copy()
    out[:3, 3] += dp
    return out


# --------------------------------------------------------------------------- planner checks

def test_joint_goal_checks(iiwa):
    names = iiwa.joint_names
    got = check_joint_goal(names[:2], [0.1, -0.2], names, iiwa.lower, iiwa.upper)
    assert got[0] == names[:2] and got[1].tolist() == [0.1, -0.2]
    for args, match in (((['nope'], [0.0]), 'not joints of the robot'),
                        ((names[:2], [0.1]), '2 names and 1 positions'),
                        ((names[:1], [np.nan]), 'is nan'),
                        ((names[:1], [3.5]), r'lbr_iiwa_joint_1 = 3.5000 rad is outside'),
                        (([names[0], names[0]], [0, 0]), 'repeat'),
                        (([], []), 'no joint names')):
        with pytest.raises(PlanRejected, match=match):
            check_joint_goal(*args, names, iiwa.lower, iiwa.upper)


def test_pose_checks():
    T = check_pose([0.1, 0.2, 0.3], [0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(T[:3, :3], rotations.rot_z(np.pi), atol=1e-12)
    with pytest.raises(PlanRejected, match='norm 2'):
        check_pose([0, 0, 0], [2.0, 0, 0, 0])
    with pytest.raises(PlanRejected, match='not finite'):
        check_pose([0, np.nan, 0], [1.0, 0, 0, 0])


def test_straight_line_when_the_line_is_reachable(iiwa):
    T0 = iiwa.fk(READY)
    Tg = shifted(T0, [-0.1, 0.15, -0.05])
    plan = plan_cartesian(iiwa, READY, Tg)
    assert not plan.via and len(plan.poses) == 1
    np.testing.assert_allclose(iiwa.fk(plan.q_goal), Tg, atol=1e-3)


def test_unreachable_goal_is_rejected_with_its_residual(iiwa):
    with pytest.raises(PlanRejected, match=r'\[2.0, 0.0, 0.5\] m is unreachable: IK position '
                                           r'error 1\.\d+ m'):
        plan_cartesian(iiwa, READY, shifted(np.eye(4), [2.0, 0.0, 0.5]))


def test_a_line_across_the_base_goes_round_through_a_retreat_via_point(iiwa):
    T0 = iiwa.fk(READY)
    # the mirror image of the start across the base: the line passes right above the
    # shoulder, closer than the folded arm reaches
    Tg = rotations.make_transform(rotations.rot_z(np.pi) @ T0[:3, :3],
                                  T0[:3, 3] * [-1.0, 1.0, 1.0])
    line = check_line(iiwa, T0, Tg, READY)
    assert not line.success and 'unreachable' in line.message
    plan = plan_cartesian(iiwa, READY, Tg)
    assert plan.via and len(plan.poses) == 2
    via = plan.poses[0][:3, 3]
    assert np.hypot(via[0], via[1]) > 0.3          # round the axis, not across it
    # both lines check out on their own, and the end is the goal
    first = check_line(iiwa, T0, plan.poses[0], READY)
    second = check_line(iiwa, plan.poses[0], Tg, first.q_end)
    assert first.success and second.success
    np.testing.assert_allclose(iiwa.fk(plan.q_goal), Tg, atol=1e-3)


def test_retreat_candidates_keep_radius_and_height_and_turn_the_tool():
    T0 = rotations.make_transform(np.eye(3), [0.6, 0.0, 0.5])
    T1 = rotations.make_transform(rotations.rot_z(np.pi / 2), [0.0, 0.4, 0.3])
    c = retreat_via_candidates(T0, T1, lifts=(0.0,))
    p = c[0][:3, 3]
    assert np.hypot(p[0], p[1]) == pytest.approx(0.5)
    assert np.arctan2(p[1], p[0]) == pytest.approx(np.pi / 4)
    assert p[2] == pytest.approx(0.4)
    np.testing.assert_allclose(c[0][:3, :3], rotations.rot_z(np.pi / 4), atol=1e-12)
    assert np.arctan2(c[2][1, 3], c[2][0, 3]) == pytest.approx(np.pi / 4 - np.pi)  # long way


def test_joint_path_waypoints_fill_missing_joints():
    w = joint_path_waypoints(['b'], [[5.0]], ['a', 'b', 'c'], [1.0, 2.0, 3.0])
    assert w.tolist() == [[1.0, 5.0, 3.0]]


# --------------------------------------------------------------------------- generator

@pytest.mark.parametrize('profile', PROFILES)
def test_joint_plan_from_rest_reaches_the_goal_within_the_limits(iiwa, profile):
    g = TrajectoryGenerator(iiwa, limits(), profile)
    g.start_state(0.0, READY)
    plan = g.plan_joints(1.0, READY, [GOAL])
    t, q, qd, qdd = plan.joint_points(TICK)
    assert (qdd is None) == (profile == 'trapezoidal')
    if qdd is None:
        qdd = np.array([plan.sample(plan.t_start + x)[2] for x in t])
    np.testing.assert_allclose(q[0], READY, atol=1e-12)
    np.testing.assert_allclose(q[-1], GOAL, atol=1e-9)
    np.testing.assert_allclose(qd[[0, -1]], 0.0, atol=1e-9)
    assert np.abs(qd).max() <= V * (1 + 1e-9) and np.abs(qdd).max() <= A * (1 + 1e-9)
    np.testing.assert_allclose(np.gradient(q, t, axis=0)[1:-1], qd[1:-1], atol=5e-3)


def commanded_stream(plans, ticks, defer=True):
    """Sample the plans' published points through the JTC-like executor, as the joint
    controller does, switching to each plan when it is handed over (at its stamp)."""
    ex = TrajectoryExecutor(7, defer_future_start=defer)
    out, k = [], 0
    for t in ticks:
        while k < len(plans) and plans[k][0] <= t:
            _, plan = plans[k]
            tt, q, qd, qdd = plan.joint_points(0.01)
            raw = RawTrajectory(tuple(str(j) for j in range(7)), plan.t_start,
                                [(tt[i], q[i], qd[i], [] if qdd is None else qdd[i])
                                 for i in range(tt.size)])
            ex.set_trajectory(validate_trajectory(raw, joints=tuple(str(j) for j in range(7)),
                                                  now=t, hold=np.zeros(7)))
            k += 1
        s = ex.update(t, READY, np.zeros(7))
        out.append((s.q, s.qd, s.qdd))
    return [np.array([o[i] for o in out]) for i in range(3)]


@pytest.mark.parametrize('profile', PROFILES)
def test_a_new_goal_mid_motion_causes_no_velocity_step(iiwa, profile):
    g = TrajectoryGenerator(iiwa, limits(), profile)
    g.start_state(0.0, READY)
    first = g.plan_joints(0.1, READY, [GOAL])
    g.accept(first)
    t_new = 0.1 + 0.45 * first.duration
    q_c, qd_c, qdd_c = g.commanded(t_new)
    assert np.abs(qd_c).max() > 0.3                              # really mid-motion
    second = g.plan_joints(t_new, q_c, [GOAL2])
    np.testing.assert_allclose(second.sample(t_new)[0], q_c, atol=1e-12)
    np.testing.assert_allclose(second.sample(t_new)[1], qd_c, atol=1e-12)
    # handed over 0.05 s before its start, as the node does; sampled at the control tick
    ticks = np.arange(0.1, second.t_end + 0.2, TICK)
    q, qd, qdd = commanded_stream([(0.1, first), (t_new - 0.05, second)], ticks)
    dv = np.abs(np.diff(qd, axis=0)).max()
    assert dv <= A * TICK * (1 + 1e-6), dv                        # one tick of a_max at most
    assert np.abs(np.diff(q, axis=0)).max() <= V * TICK * 1.01
    np.testing.assert_allclose(q[-1], GOAL2, atol=1e-9)


def test_from_moving_state_on_the_acceleration_limit_keeps_the_velocity(iiwa):
    lim = limits()
    q0, qd0 = READY, np.full(7, 0.5)
    prof = from_moving_state(q0, qd0, np.full(7, A), GOAL, lim)   # a0 on the limit
    q, qd, qdd = prof.sample(0.0)
    np.testing.assert_allclose(q, q0)
    np.testing.assert_allclose(qd, qd0, atol=1e-9)
    assert np.abs(prof.sample(np.linspace(0, prof.duration, 400))[2]).max() <= A * (1 + 1e-6)


def test_resync_plans_from_the_measured_position_when_the_arm_did_not_follow(iiwa):
    g = TrajectoryGenerator(iiwa, limits(), 'quintic', resync_tolerance=0.1)
    g.start_state(0.0, READY)
    g.accept(g.plan_joints(0.0, READY, [GOAL]))
    stuck = READY + 0.01
    plan = g.plan_joints(0.5, stuck, [GOAL2])
    np.testing.assert_allclose(plan.sample(0.5)[0], stuck)
    np.testing.assert_allclose(plan.sample(0.5)[1], 0.0)
    # a plan ahead of the measurement compares the measurement with its own time
    g = TrajectoryGenerator(iiwa, limits(), 'quintic', resync_tolerance=0.1)
    g.start_state(0.0, READY)
    g.accept(g.plan_joints(0.0, READY, [GOAL]))
    t_meas = 0.5 * g.plan.duration
    following = g.commanded(t_meas)[0]
    assert np.abs(g.commanded(t_meas + 0.2)[0] - following).max() > 0.1
    plan = g.plan_joints(t_meas + 0.2, following, [GOAL2], t_measured=t_meas)
    np.testing.assert_allclose(plan.sample(t_meas + 0.2)[1], g.commanded(t_meas + 0.2)[1])


def test_cartesian_plan_is_a_straight_timed_line_within_the_limits(iiwa):
    g = TrajectoryGenerator(iiwa, limits(), 'scurve')
    g.start_state(0.0, READY)
    T0 = iiwa.fk(READY)
    Tg = shifted(T0, [-0.1, 0.15, -0.05])
    plan = g.plan_poses(2.0, READY, [Tg])
    t, q, qd, qdd = plan.joint_points(0.01)
    assert np.abs(qd).max() <= V and np.abs(qdd).max() <= A
    p = np.array([iiwa.fk(x)[:3, 3] for x in q])          # FK of the joint samples
    d = (Tg[:3, 3] - T0[:3, 3]) / np.linalg.norm(Tg[:3, 3] - T0[:3, 3])
    off = (p - T0[:3, 3]) - np.outer((p - T0[:3, 3]) @ d, d)
    assert np.linalg.norm(off, axis=1).max() < 1e-4         # on the line, 0.1 mm
    np.testing.assert_allclose(iiwa.fk(q[-1]), Tg, atol=1e-5)
    te, T, tw, twd = plan.endpoint_points(iiwa, 0.01)
    speed = np.linalg.norm(tw[:, :3], axis=1)
    assert speed.max() == pytest.approx(0.2, rel=1e-6)      # the linear limit, reached
    np.testing.assert_allclose(T[:, :3, 3], p, atol=1e-5)   # the line agrees with FK(q)
    # the twist is the derivative of the pose
    np.testing.assert_allclose(np.gradient(T[:, :3, 3], te, axis=0)[1:-1], tw[1:-1, :3],
                               atol=2e-3)


def test_cartesian_replan_while_moving_starts_from_the_commanded_state(iiwa):
    g = TrajectoryGenerator(iiwa, limits(), 'scurve')
    g.start_state(0.0, READY)
    first = g.plan_joints(0.0, READY, [GOAL])
    g.accept(first)
    t_new = 0.5 * first.duration
    q_c, qd_c, qdd_c = g.commanded(t_new)
    Tg = shifted(iiwa.fk(READY), [0.0, -0.1, 0.05])
    plan = g.plan_poses(t_new, q_c, [Tg])
    assert not plan.pieces[0].cartesian and plan.pieces[1].cartesian   # stop, then the line
    np.testing.assert_allclose(plan.sample(t_new)[1], qd_c, atol=1e-9)
    np.testing.assert_allclose(iiwa.fk(plan.sample(plan.t_end)[0]), Tg, atol=1e-5)


def test_endpoint_motion_matches_finite_differences_of_fk(iiwa):
    rng = np.random.default_rng(2)
    q, qd, qdd = READY + rng.normal(0, 0.1, 7), rng.normal(0, 0.5, 7), rng.normal(0, 1, 7)
    T, tw, twd = endpoint_motion(iiwa, q, qd, qdd)
    np.testing.assert_allclose(T, iiwa.fk(q), atol=1e-12)
    np.testing.assert_allclose(tw, iiwa.jacobian(q) @ qd, atol=1e-12)
    h = 1e-5

    def twist_at(s):    # along q(s) = q + qd s + qdd s^2 / 2
        qs = q + qd * s + 0.5 * qdd * s * s
        return iiwa.jacobian(qs) @ (qd + qdd * s)
    np.testing.assert_allclose((twist_at(h) - twist_at(-h)) / (2 * h), twd, atol=1e-6)


def test_bad_paths_and_limits_are_rejected(iiwa):
    g = TrajectoryGenerator(iiwa, limits(), 'scurve')
    with pytest.raises(PlanRejected, match='joint path has shape'):
        g.plan_joints(0.0, READY, [[0.0] * 6])
    with pytest.raises(PlanRejected, match='fails IK'):
        g.plan_poses(0.0, READY, [shifted(np.eye(4), [2.0, 0.0, 0.5])])
    with pytest.raises(ValueError, match='GeneratorLimits.acceleration'):
        GeneratorLimits(np.ones(7), np.zeros(7), np.ones(7))
    with pytest.raises(ValueError, match='profile'):
        TrajectoryGenerator(iiwa, limits(), 'bang-bang')


def test_joint_goal_trajectory_is_the_cubic_within_the_limits(iiwa):
    """A direct joint goal: one checked point, timed by the cubic rest-to-rest move whose
    peak speed 1.5 d/T and acceleration 6 d/T^2 meet the limits (closed form)."""
    from robolab_ros.trajectories.planning import joint_goal_trajectory
    names = ['lbr_iiwa_joint_2', 'lbr_iiwa_joint_4']
    raw, goal, T = joint_goal_trajectory(names, [0.9, -1.0], IIWA_JOINTS, READY,
                                         np.full(7, 1.0), np.full(7, 2.0), iiwa.lower,
                                         iiwa.upper)
    d = np.array([0.3, 0.3])
    assert T == pytest.approx(max(np.max(1.5 * d / 1.0), np.max(np.sqrt(6 * d / 2.0))))
    np.testing.assert_allclose(goal, [0.0, 0.9, 0.0, -1.0, 0.0, 0.8, 0.0])
    assert raw.points == [(T, goal.tolist(), [0.0] * 7, [])] and raw.start_time == 0.0
    with pytest.raises(PlanRejected, match=r"names \['elbow'\] are not joints"):
        joint_goal_trajectory(['elbow'], [0.1], IIWA_JOINTS, READY, np.ones(7), np.ones(7),
                              iiwa.lower, iiwa.upper)
    with pytest.raises(PlanRejected, match='outside its limits'):
        joint_goal_trajectory(['lbr_iiwa_joint_1'], [4.0], IIWA_JOINTS, READY, np.ones(7),
                              np.ones(7), iiwa.lower, iiwa.upper)


# --------------------------------------------------------------------------- via points

VIAS = np.array([[0.3, 0.8, -0.2, -1.1, 0.2, 0.9, 0.3],
                 [0.1, 0.4, 0.3, -1.4, -0.2, 0.6, -0.3],
                 [-0.3, 0.6, 0.1, -1.0, 0.1, 1.0, 0.2]])


def closest_approach(q, via):
    """Smallest distance (rad, largest joint) of the samples ``q`` to ``via`` and its index."""
    d = np.abs(q - via).max(axis=1)
    i = int(np.argmin(d))
    return float(d[i]), i


def test_via_path_passes_every_waypoint_without_stopping_within_the_limits(iiwa):
    g = TrajectoryGenerator(iiwa, limits(), 'scurve')
    g.start_state(0.0, READY)
    plan = g.plan_joints(1.0, READY, VIAS, through=True)
    assert len(plan.pieces) == 1 and 'via path through 3 waypoint(s)' in plan.description
    # the published points, executed at the control tick as the joint controller does
    fine = 2e-4      # s: samples at most V * fine / 2 = 0.1 mrad from any instant
    ticks = np.arange(1.0, plan.t_end + 0.1, fine)
    q, qd, qdd = commanded_stream([(1.0, plan)], ticks)
    for k, via in enumerate(VIAS[:-1]):
        d, i = closest_approach(q, via)
        assert d < V * fine / 2, (k, d)                        # passes the via
        assert np.linalg.norm(qd[i]) > 0.2, (k, qd[i])        # moving there
    np.testing.assert_allclose(q[-1], VIAS[-1], atol=1e-9)
    np.testing.assert_allclose(qd[-1], 0.0, atol=1e-9)
    assert np.abs(qd).max() <= V * (1 + 1e-6) and np.abs(qdd).max() <= A * (1 + 1e-6)
    assert np.all(q >= iiwa.lower) and np.all(q <= iiwa.upper)
    # never at rest between the start and the end: it does not stop at the vias
    inside = (ticks > plan.t_start + 0.05) & (ticks < plan.t_end - 0.05)
    assert np.linalg.norm(qd[inside], axis=1).min() > 1e-3
    # faster than stopping at every waypoint with quintics (the same polynomial order) in
    # the same limits (here 3.61 s against 4.19 s; the time-optimal S-curves that stop take
    # 3.53 s: the spline is smooth, not bang-bang in jerk)
    stops = TrajectoryGenerator(iiwa, limits(), 'quintic')
    stops.start_state(0.0, READY)
    assert plan.duration < 0.9 * stops.plan_joints(1.0, READY, VIAS).duration


def test_via_path_from_a_moving_state_comes_to_rest_then_passes_the_vias(iiwa):
    g = TrajectoryGenerator(iiwa, limits(), 'scurve')
    g.start_state(0.0, READY)
    g.accept(g.plan_joints(0.0, READY, [GOAL]))
    t_new = 0.5 * g.plan.duration
    q_c, qd_c, qdd_c = g.commanded(t_new)
    plan = g.plan_joints(t_new, q_c, VIAS, through=True)
    assert len(plan.pieces) == 2
    np.testing.assert_allclose(plan.sample(t_new)[1], qd_c, atol=1e-9)
    np.testing.assert_allclose(plan.sample(t_new)[2], qdd_c, atol=1e-6)
    np.testing.assert_allclose(plan.sample(plan.t_end)[0], VIAS[-1], atol=1e-12)


def test_via_path_overshooting_a_joint_limit_is_rejected(iiwa):
    g = TrajectoryGenerator(iiwa, limits(), 'scurve')
    g.start_state(0.0, READY)
    up = iiwa.upper[3]
    vias = np.tile(READY, (2, 1))
    vias[0, 3], vias[1, 3] = up, up - 0.5      # at the limit, then back: the spline overshoots
    with pytest.raises(PlanRejected, match=r'via path through 2 waypoint\(s\): '
                                           r'lbr_iiwa_joint_4: position .* above the upper'):
        g.plan_joints(0.0, READY, vias, through=True)


def pin_fk(q):
    """Endpoint pose by pinocchio directly (not through RobotModel.fk)."""
    import pinocchio as pin
    from robolab_ros.robots import IIWA_TIP_FRAME, iiwa_urdf_path
    model = pin.buildModelFromUrdf(iiwa_urdf_path())
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.asarray(q, dtype=float))
    return data.oMf[model.getFrameId(IIWA_TIP_FRAME)].homogeneous


def test_ik_waypoints_chain_the_poses_and_name_an_unreachable_one(iiwa):
    poses = [iiwa.fk(v) for v in VIAS]
    w = ik_waypoints(iiwa, READY, poses)
    for T, q in zip(poses, w):
        np.testing.assert_allclose(pin_fk(q), T, atol=2e-6)
        assert np.all(q >= iiwa.lower) and np.all(q <= iiwa.upper)
    # seeded with the solution before: each waypoint near the configuration it came from
    assert np.abs(np.diff(np.vstack([READY, w]), axis=0)).max() < 1.0
    far = shifted(np.eye(4), [2.0, 0.0, 0.5])
    with pytest.raises(PlanRejected, match=r'pose 1 at \[2.0, 0.0, 0.5\] m is unreachable'):
        ik_waypoints(iiwa, READY, [poses[0], far])


def test_pose_goal_in_joint_space_is_ik_at_the_goal_and_a_synchronised_profile(iiwa):
    T0 = iiwa.fk(READY)
    Tg = shifted(T0, [-0.1, 0.15, -0.05])
    Tg[:3, :3] = rotations.rot_z(0.2) @ T0[:3, :3]
    q_goal, text = plan_joint_space(iiwa, READY, Tg)
    assert 'joint-space move' in text
    np.testing.assert_allclose(pin_fk(q_goal), Tg, atol=2e-6)   # IK against pinocchio's FK
    assert np.abs(q_goal - READY).max() < 0.6                  # the branch of the start
    for profile in PROFILES:
        g = TrajectoryGenerator(iiwa, limits(), profile)
        g.start_state(0.0, READY)
        plan = g.plan_joints(0.0, READY, [q_goal])
        prof = plan.pieces[0].profile
        T = prof.duration
        check_limits(prof, JointLimits(lower=iiwa.lower, upper=iiwa.upper, velocity=V,
                                       acceleration=A))
        # every joint that moves starts together and arrives together, at T
        moving = np.abs(q_goal - READY) > 1e-6
        q_late, qd_late, _ = prof.sample(0.98 * T)
        q_early, qd_early, _ = prof.sample(0.02 * T)
        assert np.all(np.abs(qd_late[moving]) > 0) and np.all(np.abs(qd_early[moving]) > 0)
        np.testing.assert_allclose(prof.sample(T)[0], q_goal, atol=1e-12)
        assert np.all(np.abs(q_late - q_goal)[moving] > 1e-9)   # none arrived early
        # the endpoint reaches the pose (FK by pinocchio), not along the straight line
        np.testing.assert_allclose(pin_fk(plan.sample(plan.t_end)[0]), Tg, atol=2e-6)

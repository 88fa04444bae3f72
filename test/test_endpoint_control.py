"""Endpoint control laws §3.4-§3.7, (4.15), (5.1), (6.6)-(6.13): the pure core.

References: the existing core (DLS inverse and projectors of inverses/task_priority,
impedance and dynamic task priority of task_dynamics), pinocchio (forward dynamics ABA, SE3
force transport), closed forms, and closed-loop kinematic simulations.
"""

import numpy as np
import pinocchio as pin
import pytest

from robolab_ros import rotations
from robolab_ros.control import endpoint_control as ec
from robolab_ros.control.endpoint_control import (DIRECT_FORCE, FORCE_ADMITTANCE, IMPEDANCE,
                                                  RESOLVED_RATE, EndpointControlParams,
                                                  EndpointController, dls_with_null_space,
                                                  dynamic_null_space_torque, limit_twist,
                                                  pose_error, scale_to_joint_limits,
                                                  wrench_on_environment)
from robolab_ros.errors import DimensionError, InputError
from robolab_ros.trajectories.endpoint import (CartesianReference, EndpointTrajectory,
                                              TimedTrajectory)
from robolab_ros.manipulator.inverses import DLSParams, adaptive_damping, dls_inverse
from robolab_ros.manipulator.task_dynamics import (cartesian_impedance_force,
                                                   dynamic_null_space_projector,
                                                   dynamic_task_priority_torque)
from robolab_ros.manipulator.task_priority import null_space_projector
from robolab_ros.robots import IIWA_READY
from robolab_ros.trajectories.cartesian import CartesianLine

RNG = np.random.default_rng(7)
READY = np.array(IIWA_READY)
Q_TEST = np.array([0.3, 0.7, -0.4, -1.2, 0.5, 0.9, -0.3])


def params(**kw):
    d = dict(mode='endpoint_position', interface='effort', kp=[10.0] * 6,
             stiffness=[1000.0] * 3 + [5.0] * 3, damping=[60.0] * 3 + [0.1] * 3,
             force_gain=[1.0] * 6, force_damping=[60.0] * 3 + [0.1] * 3,
             force_axes=[False, False, True, False, False, False], posture=READY,
             max_joint_velocity=[1.5] * 7, dynamics='gravity', null_space_task='none',
             max_linear_speed=10.0, max_angular_speed=10.0, max_force=1e4, max_torque=1e4)
    d.update(kw)
    return EndpointControlParams(**d)


def offset_pose(T, dp, rotvec=(0.0, 0.0, 0.0)):
    out = T.copy()
    out[:3, 3] += dp
    out[:3, :3] = rotations.rotation_from_vector(rotvec) @ T[:3, :3]
    return out


def test_doctests():
    import doctest
    result = doctest.testmod(ec, raise_on_error=False)
    assert result.attempted >= 3 and result.failed == 0


# -- pieces ---------------------------------------------------------------------------------

def test_pose_error_is_position_and_orientation_error_8_14():
    T = rotations.make_transform(rotations.rot_x(0.3), [0.1, 0.2, 0.3])
    rv = np.array([0.02, -0.01, 0.03])
    e, err = pose_error(offset_pose(T, [0.01, -0.02, 0.0], rv), T)
    np.testing.assert_allclose(e[:3], [0.01, -0.02, 0.0])
    theta = np.linalg.norm(rv)
    np.testing.assert_allclose(e[3:], rv / theta * np.sin(theta), atol=1e-12)   # r sin(theta)
    assert err.valid
    _, big = pose_error(offset_pose(T, [0, 0, 0], [0, 0, 2.0]), T)
    assert not big.valid and 'pi/2' in big.reason
    with pytest.raises(DimensionError, match='T_ref'):
        pose_error(np.eye(3), T)


def test_wrench_on_environment_is_the_reaction_transported_to_the_endpoint():
    R = rotations.quat_to_matrix(rotations.quat_normalize(RNG.normal(size=4)))
    p_s, p_e = RNG.normal(size=3), RNG.normal(size=3)
    f_s, m_s = RNG.normal(size=3), RNG.normal(size=3)
    got = wrench_on_environment(rotations.make_transform(R, p_s), p_e, f_s, m_s)
    # pinocchio: the sensor's wrench expressed in a frame at p_e with base-frame axes
    X = pin.SE3(np.eye(3), p_e).inverse() * pin.SE3(R, p_s)
    ref = X.act(pin.Force(f_s, m_s))
    np.testing.assert_allclose(got, -np.concatenate([ref.linear, ref.angular]), atol=1e-12)


def test_dls_with_null_space_matches_the_dls_inverse_and_projector(iiwa):
    J = iiwa.jacobian(Q_TEST)
    xdot, qn = RNG.normal(size=6), RNG.normal(size=7)
    dls = DLSParams(epsilon=0.5, lambda_max=0.05)       # wide: damping active here
    qdot, lam, smin = dls_with_null_space(J, xdot, qn, dls)
    assert lam == pytest.approx(adaptive_damping(smin, dls)) and lam > 0
    ref = dls_inverse(J, lam) @ xdot + null_space_projector(J) @ qn
    np.testing.assert_allclose(qdot, ref, atol=1e-10)
    # undamped: the task velocity is met exactly and the null-space part moves no endpoint
    qdot, lam, _ = dls_with_null_space(J, xdot, qn, DLSParams(epsilon=1e-3))
    assert lam == 0.0
    np.testing.assert_allclose(J @ qdot, xdot, atol=1e-10)


def test_dynamic_null_space_torque_matches_the_6_12_projector(iiwa):
    J, M = iiwa.jacobian(Q_TEST), iiwa.mass_matrix(Q_TEST)
    tau_n = RNG.normal(size=7)
    got = dynamic_null_space_torque(J, M, tau_n)
    np.testing.assert_allclose(got, dynamic_null_space_projector(J, M) @ tau_n, atol=1e-10)
    np.testing.assert_allclose(J @ np.linalg.solve(M, got), 0.0, atol=1e-10)


def test_dynamic_null_space_torque_at_a_singularity_matches_the_6_12_projector(iiwa):
    """Rank 5 (one row of J repeated): the rank comes from J's SVD, the projector still
    moves no endpoint and equals task_dynamics' SVD projector of the weighted Jacobian."""
    J, M = iiwa.jacobian(Q_TEST), iiwa.mass_matrix(Q_TEST)
    J[5] = J[4]
    tau_n = RNG.normal(size=7)
    got = dynamic_null_space_torque(J, M, tau_n)
    np.testing.assert_allclose(got, dynamic_null_space_projector(J, M) @ tau_n, atol=1e-9)
    np.testing.assert_allclose(J @ np.linalg.solve(M, got), 0.0, atol=1e-10)
    np.testing.assert_allclose(dynamic_null_space_torque(np.zeros((6, 7)), M, tau_n), tau_n)


def test_wrench_on_environment_fast_and_checked_paths_agree():
    R = rotations.quat_to_matrix(rotations.quat_normalize(RNG.normal(size=4)))
    T = rotations.make_transform(R, RNG.normal(size=3))
    p_e, f, m = RNG.normal(size=(3, 3))
    fast = wrench_on_environment(T, p_e, f, m)                   # arrays
    checked = wrench_on_environment(T.tolist(), list(p_e), list(f), list(m))
    np.testing.assert_allclose(fast, checked, atol=1e-14)
    with pytest.raises(InputError, match='force_sensor must be finite'):
        wrench_on_environment(T, p_e, np.array([np.nan, 0.0, 0.0]), m)
    with pytest.raises(DimensionError, match='p_endpoint'):
        wrench_on_environment(T, np.zeros(4), f, m)


def test_cartesian_reference_is_checked_when_built():
    bad = np.eye(4)
    bad[0, 0] = 2.0
    with pytest.raises(InputError, match='T'):
        CartesianReference(bad)
    with pytest.raises(DimensionError, match='twist'):
        CartesianReference(np.eye(4), np.zeros(5))
    with pytest.raises(InputError, match='accel must be finite'):
        CartesianReference(np.eye(4), np.zeros(6), np.full(6, np.inf))
    ref = CartesianReference(np.eye(4).tolist(), [0.0] * 6)
    assert ref.T.shape == (4, 4) and ref.twist.dtype == float


def test_limits_keep_directions():
    tw, hit = limit_twist(np.array([3.0, 4.0, 0.0, 0.0, 0.0, 2.0]), 1.0, 0.5)
    assert hit
    np.testing.assert_allclose(tw, [0.6, 0.8, 0.0, 0.0, 0.0, 0.5])
    qd, scale = scale_to_joint_limits(np.array([3.0, -1.0, 0.5]), np.array([1.5, 1.5, 1.5]))
    assert scale == pytest.approx(0.5)
    np.testing.assert_allclose(qd, [1.5, -0.5, 0.25])


# -- the laws -----------------------------------------------------------------------------

def test_3_4_resolved_rate_tracks_the_commanded_twist(iiwa):
    """§3.4: J qd realises xd = xd_r + Kp e, the tracking form of (3.8) through qd = J^+ xd
    (3.9) (away from singularities the DLS inverse (4.15) is exact)."""
    c = EndpointController(iiwa, params(interface='velocity', kp=[5.0] * 6))
    T = iiwa.fk(Q_TEST)
    ref = CartesianReference(offset_pose(T, [0.01, 0.0, -0.02], [0.0, 0.01, 0.0]),
                             np.array([0.05, 0.0, 0.0, 0.0, 0.0, 0.1]))
    out = c.update(Q_TEST, np.zeros(7), 0.002, ref)
    e, _ = pose_error(ref.T, T)
    np.testing.assert_allclose(iiwa.jacobian(Q_TEST) @ out.command, ref.twist + 5.0 * e,
                               atol=1e-9)
    assert out.error == pytest.approx(e)


def test_3_4_position_interface_integrates_and_clips_the_lead(iiwa):
    c = EndpointController(iiwa, params(interface='position', max_command_lead=0.02))
    ref = CartesianReference(iiwa.fk(Q_TEST), np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.0]))
    vel = EndpointController(iiwa, params(interface='velocity'))
    qdot = vel.update(Q_TEST, np.zeros(7), 0.002, ref).command
    out = c.update(Q_TEST, np.zeros(7), 0.002, ref)
    np.testing.assert_allclose(out.command, Q_TEST + 0.002 * qdot, atol=1e-12)
    for _ in range(200):                    # the arm does not move: the command stops at the lead
        out = c.update(Q_TEST, np.zeros(7), 0.002, ref)
    assert np.max(np.abs(out.command - Q_TEST)) == pytest.approx(0.02)
    assert 'command_lead' in out.limited


def test_3_5_impedance_torque_is_6_6_6_7_with_the_6_12_null_space(iiwa):
    """§3.5: tau_c = J^T F + tau_dyn (3.11), (3.12) with F = K e + D (xd_r - xd) (3.10),
    (6.7) and G(q) as tau_dyn, against task_dynamics' impedance force and dynamic
    task-priority torque (6.12)."""
    p = params(null_space_task='posture', null_space_stiffness=10.0, null_space_damping=5.0)
    c = EndpointController(iiwa, p)
    qd = RNG.normal(size=7) * 0.2
    T = iiwa.fk(Q_TEST)
    ref = CartesianReference(offset_pose(T, [0.01, -0.01, 0.02], [0.02, 0.0, -0.01]),
                             RNG.normal(size=6) * 0.05)
    out = c.update(Q_TEST, qd, 0.002, ref)
    J, M = iiwa.jacobian(Q_TEST), iiwa.mass_matrix(Q_TEST)
    e, _ = pose_error(ref.T, T)
    F = cartesian_impedance_force(e, np.zeros(6), J @ qd - ref.twist, p.stiffness, p.damping)
    tau_n = M @ (10.0 * (READY - Q_TEST) - 5.0 * qd)
    ref_tau = dynamic_task_priority_torque(J, M, F, tau_n) + iiwa.gravity(Q_TEST)
    np.testing.assert_allclose(out.command, ref_tau, atol=1e-9)


def test_3_5_full_dynamics_realises_the_reference_acceleration(iiwa):
    """With tau_dyn = M qdd_r + C qd + G and no error, pinocchio's forward dynamics gives
    exactly the reference twist rate; the null-space torque adds none."""
    p = params(dynamics='full', null_space_task='posture')
    c = EndpointController(iiwa, p)
    J = iiwa.jacobian(Q_TEST)
    qd = RNG.normal(size=7) * 0.3
    accel = np.array([1.0, -0.5, 0.3, 0.2, 0.1, -0.3])
    ref = CartesianReference(iiwa.fk(Q_TEST), J @ qd, accel)
    tau = c.update(Q_TEST, qd, 0.002, ref).command
    qdd = iiwa.aba(Q_TEST, qd, tau)
    np.testing.assert_allclose(J @ qdd + c.jdot_qdot(Q_TEST, qd), accel, atol=1e-8)
    # dynamics='gravity' is G(q) alone
    g = EndpointController(iiwa, params(dynamics='gravity'))
    np.testing.assert_allclose(g.dynamics_torque(Q_TEST, qd, J, ref), iiwa.gravity(Q_TEST))
    # Jdot qd against a central difference of J along qd
    h = 1e-6
    Jdot = (iiwa.jacobian(Q_TEST + h * qd) - iiwa.jacobian(Q_TEST - h * qd)) / (2 * h)
    np.testing.assert_allclose(c.jdot_qdot(Q_TEST, qd), Jdot @ qd, atol=1e-7)


def test_3_6_force_law_on_force_axes_impedance_on_the_others(iiwa):
    """§3.6: on the force axis F = F_r + K_F (F_r - F_m) (3.13), tau = J^T F + tau_dyn
    (3.14), (3.15); the other axes follow the impedance."""
    p = params(mode='endpoint_force', force_gain=[2.0] * 6, force_damping=[0.0] * 6)
    c = EndpointController(iiwa, p)
    T = iiwa.fk(Q_TEST)
    ref = CartesianReference(offset_pose(T, [0.01, 0.0, 0.05]))
    F_r = np.array([0.0, 0.0, -10.0, 0.0, 0.0, 0.0])
    F_m = np.array([0.0, 0.0, -4.0, 0.0, 0.0, 0.0])
    out = c.update(Q_TEST, np.zeros(7), 0.002, ref, F_r, F_m)
    J = iiwa.jacobian(Q_TEST)
    e, _ = pose_error(ref.T, T)
    F = p.stiffness * e
    F[2] = -10.0 + 2.0 * (-10.0 + 4.0)                 # (3.13): F_r + K_F (F_r - F_m)
    np.testing.assert_allclose(out.command, J.T @ F + iiwa.gravity(Q_TEST), atol=1e-9)
    # at F_m = F_r the commanded force is the reference itself: no steady-state error
    out = c.update(Q_TEST, np.zeros(7), 0.002, ref, F_r, F_r)
    F[2] = -10.0
    np.testing.assert_allclose(out.command, J.T @ F + iiwa.gravity(Q_TEST), atol=1e-9)


def test_3_7_admittance_regulates_the_force_against_a_spring_wall(iiwa):
    """Kinematic closed loop (§3.7): ideal velocity-controlled joints, a wall at z = z_w below
    the endpoint of stiffness k_w; xd = K_F (F_r - F_m) (3.16), qd = J^+ xd (3.17) brings F_m
    to F_r, other axes hold."""
    k_w, K_F = 1e4, 0.002
    p = params(mode='endpoint_force', interface='velocity', force_gain=[K_F] * 6)
    c = EndpointController(iiwa, p)
    q = READY.copy()
    T0 = iiwa.fk(q)
    z_w = T0[2, 3] - 0.002
    F_r = np.array([0.0, 0.0, -10.0, 0.0, 0.0, 0.0])
    dt = 0.002
    for _ in range(1000):
        z = iiwa.fk(q)[2, 3]
        F_m = np.array([0.0, 0.0, -k_w * max(z_w - z, 0.0), 0.0, 0.0, 0.0])
        q = q + c.update(q, np.zeros(7), dt, CartesianReference.hold(T0), F_r, F_m).command * dt
    T = iiwa.fk(q)
    assert k_w * (z_w - T[2, 3]) == pytest.approx(10.0, rel=1e-3)
    np.testing.assert_allclose(T[:2, 3], T0[:2, 3], atol=1e-4)


def test_singular_reference_beyond_reach_bounded_and_settling(iiwa):
    """Kinematic closed loop of §3.4 to a point 0.5 m beyond reach: the DLS inverse and the
    joint-speed scaling bound every speed, and the motion dies out."""
    c = EndpointController(iiwa, params(interface='velocity', max_linear_speed=0.5,
                                        max_angular_speed=1.0))
    q = READY.copy()
    shoulder = iiwa.joint_positions(q)[1]
    reach = np.linalg.norm(iiwa.fk(np.zeros(7))[:3, 3] - shoulder)
    T = iiwa.fk(q)
    d = (T[:3, 3] - shoulder) / np.linalg.norm(T[:3, 3] - shoulder)
    goal = T.copy()
    goal[:3, 3] = shoulder + d * (reach + 0.5)
    dt, speeds, lams = 0.002, [], []
    for _ in range(2500):
        out = c.update(q, np.zeros(7), dt, CartesianReference.hold(goal))
        q = q + out.command * dt
        speeds.append(np.abs(out.command).max())
        lams.append(out.damping)
    speeds = np.array(speeds)
    assert speeds.max() <= 1.5 + 1e-12
    windows = speeds[500:].reshape(4, -1).max(axis=1)
    assert np.all(np.diff(windows) <= 1e-9) and windows[-1] < 1e-2, windows
    assert max(lams) == pytest.approx(c.params.dls.lambda_max, rel=0.05)
    assert np.linalg.norm(iiwa.fk(q)[:3, 3] - shoulder) > 0.9 * reach


@pytest.mark.parametrize('task', ['posture', 'joint_limits', 'manipulability'])
def test_kinematic_null_space_tasks_move_no_endpoint(iiwa, task):
    c = EndpointController(iiwa, params(interface='velocity', null_space_task=task,
                                        null_space_gain=2.0))
    q = Q_TEST.copy()
    T0 = iiwa.fk(q)
    if task == 'posture':
        start = np.linalg.norm(READY - q)
    elif task == 'joint_limits':
        from robolab_ros.manipulator.task_priority import joint_limit_cost
        start = joint_limit_cost(q, iiwa.lower, iiwa.upper)
    else:
        start = np.sqrt(np.linalg.det(iiwa.jacobian(q) @ iiwa.jacobian(q).T))
    for _ in range(200):
        q = q + c.update(q, np.zeros(7), 0.002, CartesianReference.hold(T0)).command * 0.002
    np.testing.assert_allclose(iiwa.fk(q)[:3, 3], T0[:3, 3], atol=2e-4)
    if task == 'posture':
        assert np.linalg.norm(READY - q) < start
    elif task == 'joint_limits':
        assert joint_limit_cost(q, iiwa.lower, iiwa.upper) < start
    else:
        assert np.sqrt(np.linalg.det(iiwa.jacobian(q) @ iiwa.jacobian(q).T)) > start


def test_joint_mode_measures_only(iiwa):
    c = EndpointController(iiwa, params(mode='joint'))
    out = c.update(Q_TEST, np.zeros(7), 0.002, CartesianReference.hold(np.eye(4)))
    assert out.command is None
    np.testing.assert_allclose(out.T, iiwa.fk(Q_TEST))


def test_law_table_and_bad_parameters(iiwa):
    assert [params(mode=m, interface=i).law for m, i in [
        ('endpoint_position', 'position'), ('endpoint_position', 'velocity'),
        ('endpoint_position', 'effort'), ('endpoint_force', 'velocity'),
        ('endpoint_force', 'effort'), ('joint', 'effort')]] == \
        [RESOLVED_RATE, RESOLVED_RATE, IMPEDANCE, FORCE_ADMITTANCE, DIRECT_FORCE, None]
    with pytest.raises(InputError, match='mode'):
        params(mode='cartesian')
    with pytest.raises(DimensionError, match='kp'):
        params(kp=[1.0] * 5)
    with pytest.raises(InputError, match='stiffness'):
        params(stiffness=[-1.0] * 6)
    with pytest.raises(InputError, match='max_joint_velocity'):
        params(max_joint_velocity=[0.0] * 7)
    with pytest.raises(DimensionError, match='posture'):
        EndpointController(iiwa, params(posture=[0.0] * 6, max_joint_velocity=[1.0] * 6))
    c = EndpointController(iiwa, params())
    with pytest.raises(DimensionError, match='q'):
        c.update(np.zeros(6), np.zeros(6), 0.002, CartesianReference.hold(np.eye(4)))
    with pytest.raises(InputError, match='dt'):
        c.update(Q_TEST, np.zeros(7), 0.0, CartesianReference.hold(np.eye(4)))
    with pytest.raises(InputError, match='finite'):
        c.update(Q_TEST, np.full(7, np.nan), 0.002, CartesianReference.hold(np.eye(4)))


# -- references -----------------------------------------------------------------------------

def test_trajectory_reproduces_a_sampled_line_between_points():
    T0 = rotations.make_transform(rotations.rot_z(0.2), [0.5, 0.0, 0.4])
    T1 = rotations.make_transform(rotations.rot_z(0.6) @ rotations.rot_x(0.3), [0.6, 0.2, 0.3])
    line = CartesianLine(T0, T1, profile='quintic', duration=1.0)
    t = line.sample_times(0.05)
    P, tw, ac = line.sample(t)
    traj = EndpointTrajectory(t, P, tw, ac)
    for tt in (0.0, 0.333, 0.5, 0.777, 1.0):
        ref = traj.sample(tt)
        T_line, tw_line, _ = line.sample(tt)
        np.testing.assert_allclose(ref.T[:3, 3], T_line[:3, 3], atol=2e-5)     # Hermite
        assert np.linalg.norm(pose_error(T_line, ref.T)[0][3:]) < 1e-4        # SLERP
        np.testing.assert_allclose(ref.twist, tw_line, atol=0.02)
    end = traj.sample(5.0)
    np.testing.assert_allclose(end.T, T1, atol=1e-9)
    assert not np.any(end.twist) and not np.any(end.accel)
    # without twists: linear interpolation and its slope
    lin = EndpointTrajectory([0.0, 2.0], [T0, offset_pose(T0, [0.2, 0.0, 0.0])])
    mid = lin.sample(1.0)
    np.testing.assert_allclose(mid.T[:3, 3], T0[:3, 3] + [0.1, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(mid.twist, [0.1, 0.0, 0.0, 0.0, 0.0, 0.0], atol=1e-12)


def test_timed_trajectory_starts_from_the_current_reference():
    T0, T1 = np.eye(4), offset_pose(np.eye(4), [0.1, 0.0, 0.0])
    traj = EndpointTrajectory([1.0], [T1])
    timed = TimedTrajectory(traj, 10.0, start_reference=CartesianReference.hold(T0))
    np.testing.assert_allclose(timed.sample(10.0).T, T0)
    np.testing.assert_allclose(timed.sample(10.5).T[:3, 3], [0.05, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(timed.sample(12.0).T, T1)
    assert timed.finished(11.0) and not timed.finished(10.9)


def test_trajectory_rejects_bad_input():
    T = np.eye(4)
    with pytest.raises(InputError, match='increase strictly'):
        EndpointTrajectory([0.0, 1.0, 1.0], [T, T, T])
    with pytest.raises(InputError, match='>= 0'):
        EndpointTrajectory([-1.0], [T])
    with pytest.raises(DimensionError, match='poses'):
        EndpointTrajectory([0.0, 1.0], [T])
    with pytest.raises(DimensionError, match='twists'):
        EndpointTrajectory([0.0, 1.0], [T, T], twists=np.zeros((2, 3)))
    with pytest.raises(InputError, match='finite'):
        EndpointTrajectory([0.0, np.nan], [T, T])
    bad = T.copy()
    bad[0, 0] = 2.0
    with pytest.raises(InputError, match=r'poses\[0\]'):
        EndpointTrajectory([0.0], [bad])

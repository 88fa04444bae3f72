"""EndpointLoop: the endpoint controller's state and policy between ticks (hold, trajectory
start, wrench reference frames, the stale-sensor fallback), without DDS."""

import numpy as np
import pinocchio as pin
import pytest

from robolab_ros.control.endpoint_control import EndpointControlParams
from robolab_ros.control.endpoint_loop import EndpointLoop
from robolab_ros.errors import InputError
from robolab_ros.robots import IIWA_READY, IIWA_TIP_FRAME, iiwa_urdf_path
from robolab_ros.trajectories.endpoint import EndpointTrajectory

READY = np.array(IIWA_READY)
ZERO = np.zeros(7)
DT = 0.002


def params(**kw):
    d = dict(mode='endpoint_position', interface='velocity', kp=[10.0] * 6,
             stiffness=[1000.0] * 3 + [5.0] * 3, damping=[60.0] * 3 + [0.1] * 3,
             force_gain=[0.002] * 3 + [0.02] * 3, force_damping=[60.0] * 3 + [0.1] * 3,
             force_axes=[False, False, True, False, False, False], posture=READY,
             max_joint_velocity=[1.5] * 7, dynamics='none', null_space_task='none')
    d.update(kw)
    return EndpointControlParams(**d)


def _tip_rotation(q):
    """The tip frame's rotation from pinocchio directly (an independent FK)."""
    model = pin.buildModelFromUrdf(iiwa_urdf_path())
    data = model.createData()
    pin.framesForwardKinematics(model, data, np.asarray(q))
    return data.oMf[model.getFrameId(IIWA_TIP_FRAME)].rotation


def test_holds_the_pose_measured_first_and_ignores_old_states(iiwa):
    loop = EndpointLoop(iiwa, params(), wrench_timeout=0.2)
    first = loop.update(1.0, READY, ZERO)
    assert first.command is None                          # no interval yet
    np.testing.assert_allclose(first.reference.T, first.T)
    np.testing.assert_allclose(first.T[:3, :3], _tip_rotation(READY), atol=1e-12)
    tick = loop.update(1.0 + DT, READY, ZERO)
    np.testing.assert_allclose(tick.command.command, 0.0, atol=1e-9)   # at the pose: qd = 0
    assert loop.update(1.0 + DT, READY, ZERO) is None                   # not newer
    assert loop.update(1.0, READY, ZERO) is None
    assert loop.status() == 'holding the pose'


def test_a_trajectory_before_the_first_state_starts_with_it(iiwa):
    loop = EndpointLoop(iiwa, params(), wrench_timeout=0.2)
    T0 = iiwa.fk(READY)
    T1 = T0.copy()
    T1[2, 3] -= 0.05
    traj = EndpointTrajectory([0.0, 1.0], np.array([T0, T1]))
    assert loop.start_trajectory(traj, 0.0) is None       # no state yet: waits
    loop.update(2.0, READY, ZERO)
    assert loop.trajectory.t_start == 2.0                 # stamp 0: starts on the first state
    assert loop.status() == 'following a trajectory'
    tick = loop.update(2.5, READY, ZERO)
    assert tick.reference.T[2, 3] < T0[2, 3] - 0.01       # halfway down the line
    assert loop.start_trajectory(traj, 5.0) == 5.0        # a stamped start is kept


def test_wrench_reference_in_the_tip_frame_is_rotated_into_the_base(iiwa):
    loop = EndpointLoop(iiwa, params(), wrench_timeout=0.2)
    F_tip = np.array([0.0, 0.0, 10.0, 0.1, 0.0, 0.0])
    with pytest.raises(InputError, match='needs a joint state first'):
        loop.set_wrench_reference(F_tip, 'tip')
    loop.update(0.0, READY, ZERO)
    R = _tip_rotation(READY)
    np.testing.assert_allclose(loop.set_wrench_reference(F_tip, 'tip'),
                               np.concatenate([R @ F_tip[:3], R @ F_tip[3:]]), atol=1e-12)
    np.testing.assert_array_equal(loop.set_wrench_reference(F_tip, 'base'), F_tip)
    with pytest.raises(InputError, match=r'wrench \[nan'):
        loop.set_wrench_reference([np.nan] * 6, 'base')
    with pytest.raises(InputError, match="frame 'world'"):
        loop.set_wrench_reference(F_tip, 'world')
    np.testing.assert_array_equal(loop.wrench_reference, F_tip)   # the last good one kept


def test_sensor_reading_is_checked(iiwa):
    loop = EndpointLoop(iiwa, params(mode='endpoint_force'), wrench_timeout=0.2)
    with pytest.raises(InputError, match='non-finite wrench'):
        loop.set_sensor_reading(0.0, IIWA_TIP_FRAME, [0, 0, np.inf], [0, 0, 0])
    with pytest.raises(InputError, match='no_such_link'):
        loop.set_sensor_reading(0.0, 'no_such_link', [0, 0, 1], [0, 0, 0])


def test_a_stale_sensor_holds_the_pose_and_hands_back_without_a_command_jump(iiwa):
    """Force mode: no fresh reading -> every axis holds the pose of that moment; readings
    again -> force control resumes from the hold controller's command state."""
    loop = EndpointLoop(iiwa, params(mode='endpoint_force', interface='position'),
                        wrench_timeout=0.2)
    loop.set_wrench_reference([0.0, 0.0, -10.0, 0.0, 0.0, 0.0], 'base')
    t, q = 0.0, READY.copy()
    loop.set_sensor_reading(t, IIWA_TIP_FRAME, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    commands = []
    lost_at = None
    for k in range(400):                                  # 0.8 s; the reading is 0.2 s valid
        t = k * DT
        tick = loop.update(t, q, ZERO)
        if tick.sensor_lost:
            lost_at = t
            T_lost = tick.T
        if tick.command is not None:
            commands.append(tick.command.command.copy())
            q = tick.command.command.copy()               # a perfect position-controlled arm
        if k == 300:                                      # readings come back
            loop.set_sensor_reading(t, IIWA_TIP_FRAME, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
            assert loop.sensor_stale
            np.testing.assert_allclose(tick.reference.T, T_lost)    # held the pose
        if k == 301:
            assert not loop.sensor_stale
    assert lost_at == pytest.approx(0.2 + DT, abs=1.5 * DT)
    steps = np.abs(np.diff(np.array(commands), axis=0)).max(axis=1)
    # no jump at either switch: every step within the joint speed limit
    assert steps.max() <= 1.5 * DT + 1e-12, steps.max()
    # pushing (no contact: the reading stays 0 N) moves the endpoint down while fresh only
    z = [iiwa.fk(c)[2, 3] for c in commands]
    assert z[90] < z[0] - 1e-4                            # moving while fresh
    assert abs(z[250] - z[120]) < 1e-6                    # held while stale
    assert z[390] < z[305] - 1e-4                         # moving again after the hand-back


# -- F_m from the joint torques (4.9) ----------------------------------------------------------

def _torques_of(F, q, qd=ZERO):
    """tau of pinocchio's RNEA (qdd = 0) with the wrench F (base axes, about the tip) that
    the endpoint exerts on the environment: the environment's -F on the tip's joint."""
    model = pin.buildModelFromUrdf(iiwa_urdf_path())
    data = model.createData()
    jid = model.getJointId('lbr_iiwa_joint_7')
    pin.forwardKinematics(model, data, np.asarray(q))
    oMi = data.oMi[jid]
    on_tool = pin.SE3(np.eye(3), oMi.translation).act(pin.Force(-F[:3], -F[3:]))
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    fext[jid] = oMi.actInv(on_tool)
    return pin.rnea(model, data, np.asarray(q), np.asarray(qd), ZERO, fext)


def test_joint_torques_source_gives_the_wrench_the_torques_hold(iiwa):
    loop = EndpointLoop(iiwa, params(mode='endpoint_force'), wrench_timeout=0.2,
                        wrench_source='joint_torques')
    F = np.array([1.0, -2.0, -10.0, 0.1, 0.2, -0.3])
    qd = np.linspace(-0.3, 0.3, 7)
    first = loop.update(0.0, READY, qd, _torques_of(F, READY, qd))
    np.testing.assert_allclose(first.wrench, F, atol=1e-9)
    # the force axis (z) acts on it: F_r = F_m there -> no force-axis motion (3.16)
    loop.set_wrench_reference(F, 'base')
    tick = loop.update(DT, READY, ZERO, _torques_of(F, READY))
    np.testing.assert_allclose((iiwa.jacobian(READY) @ tick.command.command)[2], 0.0,
                               atol=1e-9)
    loop.set_wrench_reference([0.0, 0.0, -12.0, 0.0, 0.0, 0.0], 'base')
    tick = loop.update(2 * DT, READY, ZERO, _torques_of(F, READY))
    # pushing 2 N harder is asked: K_F (F_r - F_m) = 0.002 * -2 m/s along z
    assert (iiwa.jacobian(READY) @ tick.command.command)[2] == pytest.approx(-0.004, rel=1e-6)
    with pytest.raises(InputError, match="wrench_source is 'joint_torques'"):
        loop.set_sensor_reading(0.0, IIWA_TIP_FRAME, [0, 0, 1], [0, 0, 0])
    with pytest.raises(InputError, match='tau has length 6'):
        loop.update(3 * DT, READY, ZERO, np.zeros(6))
    assert loop.last_t == 2 * DT                          # the bad state changed nothing


def test_joint_torques_without_efforts_go_stale_like_the_sensor(iiwa):
    loop = EndpointLoop(iiwa, params(mode='endpoint_force'), wrench_timeout=0.2,
                        wrench_source='joint_torques')
    tau = _torques_of(np.zeros(6), READY)
    assert loop.update(0.0, READY, ZERO, tau).wrench is not None
    assert loop.update(0.1, READY, ZERO).wrench is not None    # the last estimate, fresh
    lost = loop.update(0.25, READY, ZERO)
    assert lost.wrench is None and lost.sensor_lost
    assert loop.status() == 'holding the pose (joint-torque estimate stale)'
    loop.update(0.26, READY, ZERO, tau)
    assert not loop.sensor_stale


@pytest.mark.parametrize('interface,why', [('effort', 'is its command'),
                                           ('position', 'diverges at the shipped gains')])
def test_joint_torques_refused_where_the_efforts_cannot_close_the_loop(iiwa, interface, why):
    with pytest.raises(InputError, match=f"'joint_torques' with command_interface "
                                         f"'{interface}'.*{why}"):
        EndpointLoop(iiwa, params(mode='endpoint_force', interface=interface),
                     wrench_timeout=0.2, wrench_source='joint_torques')
    with pytest.raises(InputError, match="wrench_source 'ft'"):
        EndpointLoop(iiwa, params(), wrench_timeout=0.2, wrench_source='ft')
    EndpointLoop(iiwa, params(mode='endpoint_force', interface=interface), wrench_timeout=0.2)


def test_node_parameter_check_names_wrench_source():
    from types import SimpleNamespace

    from robolab_ros.nodes.endpoint_controller import PARAMETERS, check_parameters
    from robolab_ros.ros.params import ParameterError
    p = SimpleNamespace(**{k: v.default for k, v in PARAMETERS.items()})
    assert p.wrench_source == 'sensor'
    check_parameters(p)
    p.wrench_source, p.command_interface = 'joint_torques', 'velocity'
    check_parameters(p)
    p.command_interface = 'effort'
    with pytest.raises(ParameterError, match="^parameter 'wrench_source' = 'joint_torques' is "
                                             "invalid: .*command_interface 'effort'"):
        check_parameters(p)


def test_joint_torques_and_sensor_of_the_same_wrench_command_the_same(iiwa):
    """The two sources of one wrench (the torques it makes, a tip-frame sensor reading of
    its reaction) give the same commands, null-space task on: the estimate's kinematics
    handed to the law are those it would compute itself."""
    F = np.array([0.5, -1.0, -8.0, 0.05, 0.0, 0.1])
    kw = dict(mode='endpoint_force', null_space_task='posture',
              posture=READY + 0.1)
    by_torques = EndpointLoop(iiwa, params(**kw), 0.2, wrench_source='joint_torques')
    by_sensor = EndpointLoop(iiwa, params(**kw), 0.2)
    for loop in (by_torques, by_sensor):
        loop.set_wrench_reference([0.0, 0.0, -10.0, 0.0, 0.0, 0.0], 'base')
    q = READY.copy()
    for k in range(5):
        t = k * DT
        R = _tip_rotation(q)
        by_sensor.set_sensor_reading(t, IIWA_TIP_FRAME, -R.T @ F[:3], -R.T @ F[3:])
        a = by_sensor.update(t, q, ZERO)
        b = by_torques.update(t, q, ZERO, _torques_of(F, q))
        np.testing.assert_allclose(b.wrench, a.wrench, atol=1e-9)
        if k:
            np.testing.assert_allclose(b.command.command, a.command.command, atol=1e-12)
            q = q + a.command.command * DT


def test_pause_resumes_the_trajectory_where_it_was_and_the_law_steps_one_period(iiwa):
    # a 2 s gap in the states (a cut link): the reference after pause() is the one the
    # trajectory had one period after the gap began, and the velocity command is the one
    # an unbroken loop gives for that state -- not a jump to the trajectory's end
    T0 = iiwa.fk(READY)
    T1 = T0.copy()
    T1[2, 3] -= 0.05
    traj = EndpointTrajectory([0.0, 1.0], np.array([T0, T1]))
    loops = [EndpointLoop(iiwa, params(), wrench_timeout=0.2) for _ in range(2)]
    for loop in loops:
        loop.update(2.0, READY, ZERO)
        loop.start_trajectory(traj, 0.0)
        loop.update(2.0 + DT, READY, ZERO)
    paused, plain = loops
    paused.pause(2.0)
    a = paused.update(2.0 + 2 * DT + 2.0, READY, ZERO, dt=DT)
    b = plain.update(2.0 + 2 * DT, READY, ZERO)
    np.testing.assert_allclose(a.reference.T, b.reference.T, atol=1e-12)
    np.testing.assert_allclose(a.command.command, b.command.command, atol=1e-12)
    assert np.linalg.norm(a.reference.T[:3, 3] - T0[:3, 3]) < 1e-3     # near the start


def test_restart_clock_gives_up_the_trajectory_and_holds_the_pose_measured_next(iiwa):
    """The node re-anchors the loop when its clock went back (a reset, or a state stamped
    ahead; InputGaps.went_back): the trajectory under way belongs to the old clock, so it
    is given up; the next state, at the new time, is taken as a first one (its pose held,
    no command for want of an interval), and the ticks after it command again."""
    loop = EndpointLoop(iiwa, params(), wrench_timeout=0.2)
    T0 = iiwa.fk(READY)
    T1 = T0.copy()
    T1[2, 3] -= 0.05
    loop.update(10.0, READY, ZERO)
    loop.start_trajectory(EndpointTrajectory([0.0, 1.0], np.array([T0, T1])), 0.0)
    loop.update(10.5, READY, ZERO)
    assert loop.update(3.0, READY, ZERO) is None                 # older: ignored
    loop.restart_clock()
    q = READY + np.array([0.0, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0])
    first = loop.update(3.0, q, ZERO)
    assert first.command is None and loop.trajectory is None
    np.testing.assert_allclose(first.reference.T, iiwa.fk(q), atol=1e-12)
    for k in range(1, 500):          # the command state of the old motion ramps out
        tick = loop.update(3.0 + k * DT, q, ZERO)
        np.testing.assert_allclose(tick.reference.T, first.reference.T, atol=1e-12)
    np.testing.assert_allclose(tick.command.command, 0.0, atol=1e-6)   # at the held pose
    assert loop.status() == 'holding the pose'


@pytest.mark.parametrize('mode', ['joint', 'endpoint_position'])
def test_endpoint_controller_acts_again_after_a_state_stamped_in_the_future(mode):
    """The fuzz's /joint_states stamped 1000 s ahead made every later state look old: the
    endpoint controller stopped publishing its pose (joint mode) or commanding (endpoint
    modes) for good. Now it re-anchors within max_input_gap (0.25 s, 125 states)."""
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import Float64MultiArray
    from test_joint_control import Received, joint_state_bytes, node_in_process, _wait_matched

    from robolab_ros.nodes.endpoint_controller import EndpointControllerNode
    from robolab_ros.ros.topics import COMMAND_TOPICS, ENDPOINT_POSE
    with node_in_process(EndpointControllerNode, mode=mode) as (node, probe, executor):
        if mode == 'joint':
            out = Received(probe, executor, PoseStamped, ENDPOINT_POSE, field='pose')
            pub = node.pose_pub
        else:
            out = Received(probe, executor, Float64MultiArray, COMMAND_TOPICS['position'])
            pub = node.cmd_pub
        assert _wait_matched(pub, executor)

        def drive(t0, n):
            for k in range(n):
                node._on_state(joint_state_bytes(t0 + DT * k, READY))
                out.spin()
            return t0 + DT * n
        t = drive(20.0, 50)
        before = out.settle()
        assert before >= 45
        node._on_state(joint_state_bytes(t + 1000.0, READY))
        drive(t, 400)
        after = out.settle() - before
        assert after >= 400 - 125 - 20, after
        if mode != 'joint':
            rows = np.array(out.rows[before:])
            np.testing.assert_allclose(rows, np.tile(READY, (len(rows), 1)), atol=1e-3)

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

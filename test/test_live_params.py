"""Live tuning without DDS: the params layer's accept/reject logic (ros/params.py) and the
cores' gain changes (bumpless PID of JointTrackingController, EndpointLoop.set_params)."""

import array
import math
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

from robolab_ros.control.endpoint_loop import EndpointLoop
from robolab_ros.control.joint_control import (JointControlParams, JointTrackingController,
                                               ReferenceModel)
from robolab_ros.errors import InputError
from robolab_ros.robots import IIWA_READY
from robolab_ros.ros.params import (Param, ParameterError, check_change, declare_all,
                                    finite_list, live_names, positive)
from test_endpoint_loop import params as endpoint_params

TABLE = {
    'joints': Param(['a', 'b'], 'joint names'),
    'kp': Param([1.0, 1.0], 'gain', finite_list(2), live=True),
    'timeout': Param(0.5, 's', positive, live=True),
}


def values():
    return SimpleNamespace(joints=['a', 'b'], kp=[1.0, 1.0], timeout=0.5)


# -- the params layer ----------------------------------------------------------------------

def test_a_live_parameter_is_coerced_and_checked_as_at_start():
    assert live_names(TABLE) == ['kp', 'timeout']
    assert check_change(TABLE, {'kp': [2, 3], 'timeout': 1}, values()) == \
        {'kp': [2.0, 3.0], 'timeout': 1.0}
    # rclpy hands a set double array over as an array.array
    assert check_change(TABLE, {'kp': array.array('d', [2.0, 3.0])}, values()) == \
        {'kp': [2.0, 3.0]}
    with pytest.raises(ParameterError, match=r"'timeout' = -1.0 is invalid; allowed: a "
                                             r'finite number > 0'):
        check_change(TABLE, {'timeout': -1.0}, values())
    with pytest.raises(ParameterError, match=r"'kp'.*list of 2 finite numbers \(got 3\)"):
        check_change(TABLE, {'kp': [1.0, 2.0, 3.0]}, values())
    with pytest.raises(ParameterError, match=r"'timeout': value 'x' has type str; expected "
                                             'float'):
        check_change(TABLE, {'timeout': 'x'}, values())


def test_a_structural_parameter_is_refused_with_the_reason_even_in_a_batch():
    with pytest.raises(ParameterError, match=r"'joints' is read at start only \(a "
                                             'structural parameter'):
        check_change(TABLE, {'timeout': 1.0, 'joints': ['c']}, values())
    assert check_change(TABLE, {'use_sim_time': True}, values()) == {}    # rclpy's own


def test_apply_sees_the_merged_values_and_may_still_refuse():
    seen = []

    def apply(new, changes):
        seen.append((new, changes))
        if new.kp[0] > 10:
            raise InputError('kp[0] must be <= 10 here')

    now = values()
    check_change(TABLE, {'kp': [5.0, 6.0]}, now, apply)
    new, changes = seen[-1]
    assert new.kp == [5.0, 6.0] and new.timeout == 0.5 and changes == {'kp': [5.0, 6.0]}
    assert now.kp == [1.0, 1.0]                           # the caller stores, not check_change
    with pytest.raises(InputError, match='must be <= 10'):
        check_change(TABLE, {'kp': [50.0, 6.0]}, now, apply)
    n = len(seen)
    with pytest.raises(ParameterError):                   # refused before apply is asked
        check_change(TABLE, {'timeout': 0.0}, now, apply)
    assert len(seen) == n


class FakeNode:
    """What declare_all uses of an rclpy Node, without DDS."""

    def __init__(self):
        self.params, self.callbacks, self.logged = {}, [], []

    def declare_parameter(self, name, value, descriptor):
        self.params[name] = value

    def get_parameter(self, name):
        return SimpleNamespace(value=self.params[name])

    def add_on_set_parameters_callback(self, cb):
        self.callbacks.append(cb)

    def get_logger(self):
        return SimpleNamespace(info=self.logged.append)

    def set(self, **changes):
        result = self.callbacks[0]([SimpleNamespace(name=k, value=v)
                                    for k, v in changes.items()])
        if result.successful:
            self.params.update(changes)
        return result


def test_declare_all_updates_the_namespace_only_when_everything_passes():
    node = FakeNode()
    refuse = []

    def apply(new, changes):
        if refuse:
            raise InputError(refuse[0])

    p = declare_all(node, TABLE, apply)
    r = node.set(timeout=0.25)
    assert r.successful and p.timeout == 0.25
    assert node.logged == ['parameters changed: timeout = 0.25']
    r = node.set(timeout=-1.0)
    assert not r.successful and 'allowed: a finite number > 0' in r.reason and p.timeout == 0.25
    r = node.set(joints=['x', 'y'])
    assert not r.successful and 'read at start only' in r.reason and p.joints == ['a', 'b']
    refuse.append('kp: the core refuses')
    r = node.set(kp=[2.0, 2.0], timeout=1.0)
    assert not r.successful and r.reason == 'kp: the core refuses'
    assert p.kp == [1.0, 1.0] and p.timeout == 0.25        # all or nothing


# -- bumpless PID gain change in the joint law ---------------------------------------------

def pid_params(kp, ki, kd=0.0, n=2, interface='position'):
    return JointControlParams(interface, [kp] * n, [ki] * n, [kd] * n,
                              reference_omega_n=[0.0] * n, integrate_below=math.inf)


def test_a_kp_change_does_not_step_the_command_and_the_new_gain_acts_on_new_errors():
    dt, q_d, zero = 0.002, np.array([0.5, -0.2]), np.zeros(2)
    a = JointTrackingController(pid_params(0.1, 1.0))
    b = JointTrackingController(pid_params(0.1, 1.0))
    for _ in range(50):
        ua = a.update(q_d, zero, zero, zero, zero, dt)
        b.update(q_d, zero, zero, zero, zero, dt)
    b.set_params(pid_params(0.5, 1.0))
    # the same tick on both: the integral absorbed (kp_old - kp_new) e, so no step
    np.testing.assert_allclose(b.update(q_d, zero, zero, zero, zero, dt),
                               a.update(q_d, zero, zero, zero, zero, dt), atol=1e-12)
    assert np.all(np.abs(a.update(q_d, zero, zero, zero, zero, dt) - ua) < 1e-2)
    # a new error of 0.1 rad: the command moves by the new kp times it
    q = np.array([0.1, 0.1])
    du_a = a.update(q_d, zero, zero, q, zero, dt) - a.update(q_d, zero, zero, zero, zero, dt)
    du_b = b.update(q_d, zero, zero, q, zero, dt) - b.update(q_d, zero, zero, zero, zero, dt)
    # (the second tick integrates its own error once more: - ki e dt)
    np.testing.assert_allclose(du_a, -0.1 * 0.1 - 1.0 * q_d * dt, atol=1e-12)
    np.testing.assert_allclose(du_b, -0.5 * 0.1 - 1.0 * q_d * dt, atol=1e-12)


def test_kd_and_ki_changes_are_bumpless_and_without_an_integrator_the_command_steps():
    dt, q_d, zero = 0.002, np.array([0.3, 0.3]), np.zeros(2)
    qd = np.array([0.2, -0.1])
    for new, step in ((pid_params(0.1, 1.0, kd=0.05), 0.0),     # kd: through the integral
                      (pid_params(0.1, 4.0), 0.0),              # ki: I is in output units
                      (pid_params(0.4, 0.0), 0.3 * 0.3)):       # ki = 0: steps by dkp e
        a = JointTrackingController(pid_params(0.1, 1.0, interface='velocity'))
        b = JointTrackingController(pid_params(0.1, 1.0, interface='velocity'))
        for _ in range(20):
            a.update(q_d, zero, zero, zero, qd, dt)
            b.update(q_d, zero, zero, zero, qd, dt)
        b.set_params(replace(new, interface='velocity'))
        ua, ub = a.update(q_d, zero, zero, zero, qd, dt), b.update(q_d, zero, zero, zero, qd, dt)
        # ua and ub differ by the new integral rate only, O(dt), or by the step
        np.testing.assert_allclose(ub - ua, step, atol=4.0 * 0.3 * dt)


def test_set_params_keeps_the_interface_and_the_reference_state():
    ctrl = JointTrackingController(JointControlParams('position', [0.1] * 2, [1.0] * 2,
                                                      [0.0] * 2, reference_omega_n=[10.0] * 2))
    zero = np.zeros(2)
    for _ in range(10):
        ctrl.update(np.array([1.0, 1.0]), zero, zero, zero, zero, 0.002)
    r = ctrl.reference.r.copy()
    ctrl.set_params(replace(ctrl.params, reference_omega_n=np.array([20.0, 20.0])))
    np.testing.assert_array_equal(ctrl.reference.r, r)             # state kept
    np.testing.assert_allclose(ctrl.reference.kp, 400.0)
    with pytest.raises(InputError, match="keeps 'position'"):
        ctrl.set_params(replace(ctrl.params, interface='velocity'))
    with pytest.raises(InputError, match='omega_n has 3 values; expected 2'):
        ReferenceModel([1.0, 1.0]).set_gains([1.0, 1.0, 1.0])


# -- the endpoint loop --------------------------------------------------------------------

def test_endpoint_loop_takes_new_gains_without_resetting_the_command(iiwa):
    ready, zero = np.array(IIWA_READY), np.zeros(7)
    loop = EndpointLoop(iiwa, endpoint_params(interface='position'), wrench_timeout=0.2)
    loop.update(1.0, ready, zero)
    loop.update(1.002, ready, zero)
    q_command = loop.ctrl.q_command.copy()
    new = replace(loop.params, kp=np.full(6, 2.0), max_linear_speed=0.1)
    loop.set_params(new, wrench_timeout=0.3)
    assert loop.params is new and loop.wrench_timeout == 0.3
    np.testing.assert_array_equal(loop.ctrl.q_command, q_command)   # not reset
    assert loop._hold_ctrl.params.mode == 'endpoint_position'
    np.testing.assert_allclose(loop._hold_ctrl.params.kp, 2.0)
    with pytest.raises(InputError, match="mode 'endpoint_force': a running controller"):
        loop.set_params(replace(new, mode='endpoint_force'))
    with pytest.raises(InputError, match='wrench_timeout must be > 0'):
        loop.set_params(new, wrench_timeout=0.0)
    with pytest.raises(InputError, match='max_force must be finite and > 0'):
        replace(new, max_force=-1.0)                  # the frozen dataclass validates
    assert loop.params is new and loop.wrench_timeout == 0.3

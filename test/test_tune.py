"""``robolab tune zn`` (2.4.2): the reaction-curve fit on a synthetic FOPDT with known K, L, T,
the command end to end on the in-process PyBullet arm, and on a recorded step in a bag."""

import math
import re

import numpy as np
import pytest
import yaml

from robolab_ros.control import tune
from robolab_ros.control.tuning import fopdt_step, zn_gains
from robolab_ros.robots import IIWA_JOINTS


def test_fit_recovers_k_l_t_of_a_first_order_lag_with_dead_time():
    K, L, T, u = 2.5, 0.3, 1.2, 0.4
    t = np.arange(0.0, 12.0, 1e-3)
    y = 0.7 + K * u * (1 - np.exp(-np.maximum(t - L, 0.0) / T))   # closed form, by hand
    rec = tune.StepRecord(t, y, u, 'j', 'synthetic')
    r = tune.fit(rec)
    assert r.K == pytest.approx(K, rel=1e-3)
    assert r.L == pytest.approx(L, abs=2e-3)
    assert r.T == pytest.approx(T, rel=2e-3)
    assert r.residual < 2e-3 * K * u                  # the model is the data
    np.testing.assert_allclose(fopdt_step(t, K, L, T, u, 0.7), y, atol=1e-12)
    g = r.gains['PID']                                # the table, 1.2 T/(K L), 2 L, 0.5 L
    assert g['kp'] == pytest.approx(1.2 * T / (K * L), rel=1e-2)
    assert g['ki'] == pytest.approx(g['kp'] / (2 * L), rel=1e-2)
    assert g['kd'] == pytest.approx(g['kp'] * 0.5 * L, rel=1e-2)
    # a second-order lag is not a FOPDT: the fit says so by its residual
    y2 = 1 - np.exp(-t) * (1 + t)
    r2 = tune.fit(tune.StepRecord(t, y2, 1.0, 'j', 'synthetic'))
    assert r2.residual > 10 * r.residual / (K * u)


def test_params_yaml_tunes_one_joint_and_keeps_the_others():
    r = tune.fit(tune.StepRecord(np.arange(0, 12, 1e-3),
                                 fopdt_step(np.arange(0, 12, 1e-3), 1.0, 0.2, 1.0), 1.0, 'b',
                                 'synthetic'))
    p = tune.controller_params(r, 'b', ['a', 'b', 'c'], 'PI')['joint_controller'][
        'ros__parameters']
    assert p['kp'] == [0.1, r.gains['PI']['kp'], 0.1]
    assert p['ki'] == [1.0, r.gains['PI']['ki'], 1.0]
    assert p['tau_f'] == [0.0, 0.0, 0.0]              # PI: no derivative, no filter
    with pytest.raises(ValueError, match='law'):
        tune.controller_params(r, 'b', ['a', 'b'], 'PIDF')
    with pytest.raises(ValueError, match='joint'):
        tune.controller_params(r, 'z', ['a', 'b'])


def test_the_command_on_the_sim_arm_end_to_end(tmp_path, capsys):
    out = tmp_path / 'jc.yaml'
    joint = 'lbr_iiwa_joint_4'
    assert tune.main(['zn', '--sim', '--joint', joint, '--step', '0.2', '--params-out',
                      str(out)]) == 0
    text = capsys.readouterr().out
    K, L, T = (float(re.search(rf'\b{k} = ([-+.e\d]+)', text).group(1)) for k in 'KLT')
    # a position servo: static gain 1 (less the change of the gravity droop); the finite
    # servo of the plant is critically damped at omega_s = 60 rad/s, whose step response
    # 1 - (1 + w t) e^{-w t} has the tangent T = e / w and L = (3 - e) / w (+ the 2 ms delay)
    w = 60.0
    assert K == pytest.approx(1.0, abs=0.03)
    assert T == pytest.approx(math.e / w, rel=0.25)
    assert 0.002 < L < 0.002 + 2 * (3 - math.e) / w
    assert 'fit residual' in text and '| PID |' in text
    params = yaml.safe_load(out.read_text())['joint_controller']['ros__parameters']
    j = list(IIWA_JOINTS).index(joint)
    g = zn_gains(K, L, T)['PID']
    assert params['kp'][j] == pytest.approx(g['kp'], rel=1e-3)    # the printed 4 digits
    assert params['ki'][j] == pytest.approx(g['ki'], rel=1e-3)
    assert params['kd'][j] == pytest.approx(g['kd'], rel=1e-3)
    assert params['kp'][0] == 0.1 and params['joints'] == list(IIWA_JOINTS)
    # the ideal PyBullet motor saturates and overshoots: not S-shaped, exit 1 with the reason
    assert tune.main(['zn', '--sim', '--joint', 'lbr_iiwa_joint_2', '--motor-loop',
                      'ideal']) == 1
    assert 'not monotone' in capsys.readouterr().err


def test_the_command_on_a_recorded_step(tmp_path, capsys):
    from rosbags.rosbag2 import Writer
    from rosbags.typesys import Stores, get_typestore

    rec = tune.sim_step('lbr_iiwa_joint_6', step=-0.15, duration=1.5, delay=0.0)
    store = get_typestore(Stores.ROS2_JAZZY)
    JS = store.types['sensor_msgs/msg/JointState']
    F = store.types['std_msgs/msg/Float64MultiArray']
    H = store.types['std_msgs/msg/Header']
    Time = store.types['builtin_interfaces/msg/Time']
    L = store.types['std_msgs/msg/MultiArrayLayout']
    path = tmp_path / 'step'
    n = len(IIWA_JOINTS)
    t0 = 3.0                                                    # bag time of the step, s
    with Writer(path, version=8) as w:
        cj = w.add_connection('/joint_states', JS.__msgtype__, typestore=store)
        cc = w.add_connection('/forward_position_controller/commands', F.__msgtype__,
                              typestore=store)
        j = list(IIWA_JOINTS).index('lbr_iiwa_joint_6')
        times = np.concatenate([t0 - np.arange(1, 50)[::-1] * 0.002, t0 + rec.t])
        ys = np.concatenate([np.full(49, rec.y[0]), rec.y])
        for tk, yk in zip(times, ys):
            ns = int(round(tk * 1e9))
            pos = np.zeros(n)
            pos[j] = yk
            msg = JS(header=H(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=''),
                     name=list(IIWA_JOINTS), position=pos, velocity=np.zeros(n),
                     effort=np.zeros(n))
            w.write(cj, ns, store.serialize_cdr(msg, JS.__msgtype__))
            c = np.zeros(n)
            c[j] = rec.u_step if tk >= t0 - 1e-9 else 0.0
            w.write(cc, ns - 1000, store.serialize_cdr(
                F(layout=L(dim=[], data_offset=0), data=c), F.__msgtype__))
    assert tune.main(['zn', '--bag', str(path), '--joint', 'lbr_iiwa_joint_6']) == 0
    text = capsys.readouterr().out
    direct = tune.fit(rec)
    assert f'K = {direct.K:.4g}' in text and f'T = {direct.T:.4g}' in text
    assert 'step -0.15 rad' in text
    assert tune.main(['zn', '--bag', str(path), '--joint', 'nope']) == 1
    assert 'nope' in capsys.readouterr().err

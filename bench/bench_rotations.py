"""Benchmarks of robolab_ros.rotations: single conversions and 10^4 batches against scipy.

Also the accuracy of Shepperd's method against the literal (8.23)-(8.26) of the notes.
Run with ``python -m bench rotations``.
"""

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from bench.common import Table, time_us
from robolab_ros import rotations as rot


def _single_table(repeat):
    rng = np.random.default_rng(0)
    S = Rotation.random(2, random_state=1)
    R, R2 = S.as_matrix()
    q, q2 = rot.quat_from_matrix(R), rot.quat_from_matrix(R2)
    ang = np.array([0.3, -0.2, 0.1])
    v = rng.standard_normal(3)
    T, T2 = rot.make_transform(R, [1.0, 2.0, 3.0]), rot.make_transform(R2, [0.0, -1.0, 0.5])
    s_ref, s_act = Rotation.from_matrix(R), Rotation.from_matrix(R2)
    slerp_ref = Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([R, R2])))
    cases = [
        ('quat_from_matrix', lambda: rot.quat_from_matrix(R),
         'from_matrix().as_quat()', lambda: Rotation.from_matrix(R).as_quat()),
        ('quat_to_matrix', lambda: rot.quat_to_matrix(q),
         'from_quat().as_matrix()', lambda: Rotation.from_quat(q).as_matrix()),
        ("matrix_to_euler 'zyx'", lambda: rot.matrix_to_euler(R, 'zyx'),
         "from_matrix().as_euler('ZYX')", lambda: Rotation.from_matrix(R).as_euler('ZYX')),
        ("euler_to_matrix 'zyx'", lambda: rot.euler_to_matrix(ang, 'zyx'),
         "from_euler('ZYX').as_matrix()", lambda: Rotation.from_euler('ZYX', ang).as_matrix()),
        ('rotation_vector', lambda: rot.rotation_vector(R),
         'from_matrix().as_rotvec()', lambda: Rotation.from_matrix(R).as_rotvec()),
        ('rotation_from_vector', lambda: rot.rotation_from_vector(v),
         'from_rotvec().as_matrix()', lambda: Rotation.from_rotvec(v).as_matrix()),
        ('quat_multiply', lambda: rot.quat_multiply(q, q2),
         '(r1 * r2).as_quat(), prebuilt', lambda: (s_ref * s_act).as_quat()),
        ('quat_rotate', lambda: rot.quat_rotate(q, v),
         'r.apply(v), prebuilt', lambda: s_ref.apply(v)),
        ('slerp, scalar s', lambda: rot.slerp(q, q2, 0.3),
         'Slerp(s), prebuilt', lambda: slerp_ref(0.3)),
        ("orientation_error 'axis_angle'", lambda: rot.orientation_error(R, R2),
         '(r_ref * r_act.inv()).as_rotvec()', lambda: (s_ref * s_act.inv()).as_rotvec()),
        ("orientation_error 'cross'", lambda: rot.orientation_error(R, R2, 'cross'), '', None),
        ('validate_rotation', lambda: rot.validate_rotation(R), '', None),
        ('compose(T1, T2)', lambda: rot.compose(T, T2), 'T1 @ T2', lambda: T @ T2),
        ('inverse_transform', lambda: rot.inverse_transform(T),
         'np.linalg.inv(T)', lambda: np.linalg.inv(T)),
        ('transform_points, 1 point', lambda: rot.transform_points(T, v),
         'R @ p + t', lambda: T[:3, :3] @ v + T[:3, 3]),
    ]
    rows = []
    for name, fn, ref_name, ref in cases:
        med, p99 = time_us(fn, repeat)
        ref_med = time_us(ref, repeat)[0] if ref is not None else float('nan')
        rows.append([name, med, p99, ref_name or '-', ref_med])
    return Table('rotations: one call (us; inputs validated)',
                 ['function', 'median us', 'p99 us', 'scipy / numpy equivalent', 'median us'],
                 rows)


def _batch_table(n=10_000, repeat=20):
    S = Rotation.random(n, random_state=2)
    M = S.as_matrix()
    q = rot.quat_from_matrix(M)
    ang = S.as_euler('ZYX')
    s = np.linspace(0.0, 1.0, n)
    q0, q1 = q[0], q[1]
    slerp_ref = Slerp([0.0, 1.0], Rotation.from_quat(rot.quat_to_xyzw(q[:2])))
    cases = [
        ('quat_from_matrix', lambda: rot.quat_from_matrix(M),
         lambda: Rotation.from_matrix(M).as_quat()),
        ("matrix_to_euler 'zyx'", lambda: rot.matrix_to_euler(M, 'zyx'),
         lambda: Rotation.from_matrix(M).as_euler('ZYX')),
        ("euler_to_matrix 'zyx'", lambda: rot.euler_to_matrix(ang[:, ::-1], 'zyx'),
         lambda: Rotation.from_euler('ZYX', ang).as_matrix()),
        ('rotation_vector', lambda: rot.rotation_vector(M),
         lambda: Rotation.from_matrix(M).as_rotvec()),
        ('quat_to_matrix', lambda: rot.quat_to_matrix(q),
         lambda: Rotation.from_quat(rot.quat_to_xyzw(q)).as_matrix()),
        ('slerp, 10^4 values of s', lambda: rot.slerp(q0, q1, s), lambda: slerp_ref(s)),
    ]
    rows = []
    for name, fn, ref in cases:
        med = time_us(fn, repeat, warmup=2)[0]
        ref_med = time_us(ref, repeat, warmup=2)[0]
        rows.append([name, med / n * 1e3, ref_med / n * 1e3, ref_med / med])
    return Table(f'rotations: batches of {n} (ns per item)',
                 ['function', 'ours ns/item', 'scipy ns/item', 'scipy / ours'], rows)


def _accuracy_table(n=10_000):
    rng = np.random.default_rng(3)
    d = rng.standard_normal((n, 3))
    axes = d / np.linalg.norm(d, axis=1, keepdims=True)
    rows = []
    for label, theta in (('uniform angle in [0, pi]', rng.uniform(0, np.pi, n)),
                         ('near pi: pi - [1e-8, 1e-2]', np.pi - np.logspace(-8, -2, n)),
                         ('small: [1e-10, 1e-4]', np.logspace(-10, -4, n))):
        q_true = rot.quat_from_axis_angle(axes, theta)        # (cos, sin r), w >= 0 here
        M = rot.quat_to_matrix(q_true)
        err_s = np.abs(rot.quat_from_matrix(M) - q_true).max()
        err_n = np.abs(rot.quat_from_matrix_notes(M) - q_true).max()
        rows.append([label, err_s, err_n])
    return Table(f'quaternion from matrix: max |q - q_true| over {n} rotations',
                 ['rotations', "Shepperd (quat_from_matrix)", 'notes (8.23)-(8.26)'], rows)


def run(repeat=2000):
    return [_single_table(repeat), _batch_table(), _accuracy_table()]

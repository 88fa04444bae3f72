"""Tests of robolab_ros.rotations against scipy.spatial.transform and closed forms.

scipy's conventions differ from ours in two places, converted explicitly here: scipy
quaternions are (x, y, z, w) (ours (w, x, y, z)), and scipy's Euler sequences are upper case
for intrinsic, lower case for extrinsic (ours: lower case plus ``extrinsic=``).

Tolerance: 1e-12 everywhere unless a comment says why a point needs more.
"""

import warnings

import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

import robolab_ros.rotations as rot
from robolab_ros.errors import DimensionError, InputError

N = 10_000
TOL = 1e-12
TAIT_BRYAN = ['xyz', 'xzy', 'yxz', 'yzx', 'zxy', 'zyx']
PROPER = ['xyx', 'xzx', 'yxy', 'yzy', 'zxz', 'zyz']
SEQS = TAIT_BRYAN + PROPER
# theta = pi and other edge axes, including ones that are not axis aligned
EDGE_AXES = np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [0, -1, 1], [1, -2, 3],
                      [-1, -1, -1], [0.3, 0.2, -0.9]], dtype=float)
EDGE_AXES /= np.linalg.norm(EDGE_AXES, axis=1, keepdims=True)


@pytest.fixture(scope='module')
def rand():
    """10^4 uniformly random rotations (scipy), their matrices and (w, x, y, z) quaternions."""
    S = Rotation.random(N, random_state=12345)
    q = S.as_quat(canonical=True)[:, [3, 0, 1, 2]]
    return S, S.as_matrix(), q


def scipy_seq(seq, extrinsic):
    return seq if extrinsic else seq.upper()


def wrap(a):
    """Angle difference mapped to (-pi, pi]."""
    return np.angle(np.exp(1j * np.asarray(a)))


def same_rotation_quat(q1, q2):
    """max |q1 - q2| up to the sign ambiguity q ~ -q, per row."""
    q1, q2 = np.atleast_2d(q1), np.atleast_2d(q2)
    return np.minimum(np.abs(q1 - q2).max(-1), np.abs(q1 + q2).max(-1)).max()



# ----------------------------------------------------------------------------------------------
# rotation matrices
# ----------------------------------------------------------------------------------------------

def test_validate_rotation_accepts_rotations(rand):
    _, M, _ = rand
    out = rot.validate_rotation(M)
    assert out.shape == (N, 3, 3)
    assert rot.is_rotation(M) and rot.is_rotation(M[0]) and rot.is_rotation(np.eye(3))
    assert rot.validate_rotation([[1, 0, 0], [0, 1, 0], [0, 0, 1]]).dtype == float


def test_validate_rotation_names_the_defect():
    with pytest.raises(DimensionError, match=r'R has shape \(3, 4\)'):
        rot.validate_rotation(np.zeros((3, 4)))
    with pytest.raises(DimensionError, match=r'R_wb has shape \(9,\)'):
        rot.validate_rotation(np.eye(3).ravel(), name='R_wb')
    bad = np.eye(3)
    bad[1, 2] = np.nan
    with pytest.raises(InputError, match=r'finite.*R\[1, 2\]'):
        rot.validate_rotation(bad)
    with pytest.raises(InputError, match=r'not orthonormal: max \|R\^T R - I\| = 2\.001e-03'):
        rot.validate_rotation(rot.rot_z(0.4) * 1.001)
    with pytest.raises(InputError, match=r'det = -1 \(a reflection'):
        rot.validate_rotation(np.diag([1.0, -1.0, 1.0]))
    with pytest.raises(InputError, match=r'not orthonormal.*and det = -2'):
        rot.validate_rotation(np.diag([1.0, -2.0, 1.0]))
    stack = np.stack([np.eye(3), np.eye(3), -np.eye(3)])
    with pytest.raises(InputError, match=r'R\[2\] has det = -1'):
        rot.validate_rotation(stack)
    with pytest.raises(InputError, match='numeric'):
        rot.validate_rotation('eye')
    # the tolerance is honoured
    noisy = rot.rot_x(0.2) + 1e-8
    assert rot.is_rotation(noisy, tol=1e-6) and not rot.is_rotation(noisy)
    for x in (np.zeros((3, 4)), bad, np.diag([1.0, 1.0, -1.0]), 2 * np.eye(3), 'x', None):
        assert rot.is_rotation(x) is False


def test_validate_rotation_sees_every_column_pair():
    # unit columns, only the pair (p, q) is not orthogonal (dot 0.1): each pair is checked
    for p, q in ((0, 1), (0, 2), (1, 2)):
        A = np.eye(3)
        A[:, q] = np.sqrt(1 - 0.1 ** 2) * A[:, q] + 0.1 * A[:, p]
        for X, label in ((A, 'R'), (np.stack([np.eye(3), A]), r'R\[1\]')):
            with pytest.raises(InputError, match=label + r' is not orthonormal: max \|R\^T R '
                               r'- I\| = 1\.000e-01'):
                rot.validate_rotation(X)
    # and a column that is not unit length
    with pytest.raises(InputError, match=r'= 4\.040e-02'):
        rot.validate_rotation(np.diag([1.0, 1.0, 1.02]))


def test_project_to_so3_matches_scipy_nearest_rotation(rand):
    S, M, _ = rand
    rng = np.random.default_rng(7)
    noisy = M[:1000] + 1e-3 * rng.standard_normal((1000, 3, 3))
    P = rot.project_to_so3(noisy)
    assert rot.is_rotation(P, tol=1e-14)
    # scipy's from_matrix orthogonalises a non-orthogonal input to the nearest rotation
    ref = Rotation.from_matrix(noisy).as_matrix()
    assert np.abs(P - ref).max() < 1e-12
    # optimality: no small perturbation of the answer is closer to the input (Frobenius)
    d0 = np.linalg.norm(noisy[0] - P[0])
    for rv in 1e-4 * rng.standard_normal((50, 3)):
        assert np.linalg.norm(noisy[0] - rot.rotation_from_vector(rv) @ P[0]) > d0
    # a rotation is a fixed point; a near-reflection is mapped to det +1
    assert np.abs(rot.project_to_so3(M[5]) - M[5]).max() < TOL
    Pr = rot.project_to_so3(np.diag([1.0, 1.0, -0.9]) @ M[3])
    assert np.linalg.det(Pr) > 0 and rot.is_rotation(Pr, tol=1e-14)
    with pytest.raises(InputError, match='rank < 2'):
        rot.project_to_so3(np.outer([1.0, 2.0, 3.0], [0.0, 1.0, 0.0]))
    with pytest.raises(InputError, match='rank < 2'):
        rot.project_to_so3(np.zeros((3, 3)))


@pytest.mark.parametrize('fn, axis', [(rot.rot_x, 'x'), (rot.rot_y, 'y'), (rot.rot_z, 'z')])
def test_elementary_rotations_match_scipy(fn, axis):
    a = np.linspace(-7.0, 7.0, 101)
    ref = Rotation.from_euler(axis, a[:, None]).as_matrix()
    assert np.abs(fn(a) - ref).max() < TOL
    assert np.abs(fn(0.3) - Rotation.from_euler(axis, 0.3).as_matrix()).max() < TOL
    assert fn(0.3).shape == (3, 3)
    with pytest.raises(InputError, match='a must be finite'):
        fn(np.inf)


def test_skew_is_cross_product():
    rng = np.random.default_rng(3)
    v, w = rng.standard_normal((2, 100, 3))
    assert np.abs(np.einsum('nij,nj->ni', rot.skew(v), w) - np.cross(v, w)).max() < TOL


# ----------------------------------------------------------------------------------------------
# Euler angles
# ----------------------------------------------------------------------------------------------

@pytest.mark.parametrize('extrinsic', [False, True])
@pytest.mark.parametrize('seq', SEQS)
def test_euler_against_scipy(rand, seq, extrinsic):
    S, M, _ = rand
    sseq = scipy_seq(seq, extrinsic)
    res = rot.matrix_to_euler(M, seq, extrinsic)
    assert res.angles.shape == (N, 3) and not np.any(res.gimbal_lock)
    # random rotations are away from gimbal lock: the solution in the ranges is unique
    ref = S.as_euler(sseq)
    assert np.abs(wrap(res.angles - ref)).max() < 1e-12
    # matrix -> angles -> matrix, and angles -> matrix against scipy's from_euler
    assert np.abs(rot.euler_to_matrix(res.angles, seq, extrinsic) - M).max() < TOL
    assert np.abs(rot.euler_to_matrix(ref, seq, extrinsic) - M).max() < TOL
    # and against scipy's from_euler on angles outside the principal ranges
    big = np.random.default_rng(1).uniform(-7, 7, (1000, 3))
    assert np.abs(rot.euler_to_matrix(big, seq, extrinsic)
                  - Rotation.from_euler(sseq, big).as_matrix()).max() < TOL
    # ranges: middle angle in [-pi/2, pi/2] (Tait-Bryan) or [0, pi] (proper)
    lo, hi = (0.0, np.pi) if seq in PROPER else (-np.pi / 2, np.pi / 2)
    assert res.angles[:, 1].min() >= lo and res.angles[:, 1].max() <= hi
    assert np.abs(res.angles).max() <= np.pi
    one = rot.matrix_to_euler(M[0], seq, extrinsic)
    assert one.angles.shape == (3,) and one.gimbal_lock is False


def test_euler_to_matrix_intrinsic_extrinsic_definitions():
    a, b, c = 0.4, -1.1, 2.5
    Rx, Ry, Rz = rot.rot_x, rot.rot_y, rot.rot_z
    assert np.abs(rot.euler_to_matrix([a, b, c], 'zyx') - Rz(a) @ Ry(b) @ Rx(c)).max() < TOL
    assert np.abs(rot.euler_to_matrix([a, b, c], 'zyx', True) - Rx(c) @ Ry(b) @ Rz(a)).max() \
        < TOL
    assert np.abs(rot.euler_to_matrix([a, b, c], 'zxz') - Rz(a) @ Rx(b) @ Rz(c)).max() < TOL


@pytest.mark.parametrize('extrinsic', [False, True])
@pytest.mark.parametrize('seq', SEQS)
def test_euler_gimbal_lock(seq, extrinsic):
    rng = np.random.default_rng(abs(hash((seq, extrinsic))) % 2**32)
    sseq = scipy_seq(seq, extrinsic)
    mids = [0.0, np.pi] if seq in PROPER else [np.pi / 2, -np.pi / 2]
    for mid in mids:
        for a, c in rng.uniform(-np.pi, np.pi, (8, 2)):
            R = rot.euler_to_matrix([a, mid, c], seq, extrinsic)
            res = rot.matrix_to_euler(R, seq, extrinsic)
            assert res.gimbal_lock is True
            assert np.all(np.isfinite(res.angles))
            assert res.angles[2] == 0.0                        # documented choice
            assert abs(wrap(res.angles[1] - mid)) < 1e-7      # acos-free, but mid is rounded
            assert np.abs(rot.euler_to_matrix(res.angles, seq, extrinsic) - R).max() < TOL
            with warnings.catch_warnings():
                warnings.simplefilter('ignore', UserWarning)  # scipy warns at gimbal lock
                ref = Rotation.from_matrix(R).as_euler(sseq)
            # scipy makes the same choice (third angle 0); angles near +-pi compared mod 2 pi
            assert np.abs(wrap(res.angles - ref)).max() < 1e-12
    # identity is a gimbal lock of every proper Euler sequence and of no Tait-Bryan one
    assert rot.matrix_to_euler(np.eye(3), seq, extrinsic).gimbal_lock is (seq in PROPER)


def test_euler_near_gimbal_lock_round_trip():
    # just outside the lock threshold the general branch is taken; Day's compensation keeps
    # the round trip exact even though t1 alone is ill-conditioned there
    for d in (1e-8, 1e-6, 1e-4):
        for seq, mid in (('zyx', np.pi / 2), ('zxz', 0.0), ('yzy', np.pi)):
            sign = -1.0 if mid == np.pi else 1.0
            R = rot.euler_to_matrix([0.7, mid - sign * d, -0.4], seq)
            res = rot.matrix_to_euler(R, seq)
            assert res.gimbal_lock is False
            assert np.abs(rot.euler_to_matrix(res.angles, seq) - R).max() < TOL
    # inside the threshold: flagged; the reconstruction error is bounded by ~lock_tol
    R = rot.euler_to_matrix([0.7, np.pi / 2 - 1e-10, -0.4], 'zyx')
    res = rot.matrix_to_euler(R, 'zyx')
    assert res.gimbal_lock is True and res.angles[2] == 0.0
    assert np.abs(rot.euler_to_matrix(res.angles, 'zyx') - R).max() < 1e-9
    assert rot.matrix_to_euler(R, 'zyx', lock_tol=1e-12).gimbal_lock is False


def test_euler_batch_lock_flags():
    ang = np.array([[0.1, 0.2, 0.3], [0.1, np.pi / 2, 0.3], [0.5, -np.pi / 2, -0.3]])
    res = rot.matrix_to_euler(rot.euler_to_matrix(ang, 'xyz'), 'xyz')
    assert res.gimbal_lock.tolist() == [False, True, True]
    assert np.abs(res.angles[0] - ang[0]).max() < TOL


@pytest.mark.parametrize('seq, match', [('XYZ', 'lowercase'), ('xxy', 'repeats'),
                                        ('xyy', 'repeats'), ('xy', "3 letters"),
                                        ('abc', '3 letters'), (123, '3 letters')])
def test_euler_bad_sequence(seq, match):
    with pytest.raises(InputError, match=match):
        rot.euler_to_matrix([0.0, 0.0, 0.0], seq)
    with pytest.raises(InputError, match=match):
        rot.matrix_to_euler(np.eye(3), seq, extrinsic=True)


def test_euler_bad_angles():
    with pytest.raises(DimensionError, match=r'angles has shape \(2,\)'):
        rot.euler_to_matrix([0.0, 0.0], 'xyz')
    with pytest.raises(InputError, match='angles must be finite'):
        rot.euler_to_matrix([0.0, np.nan, 0.0], 'xyz')
    with pytest.raises(InputError, match='R has det'):
        rot.matrix_to_euler(-np.eye(3), 'xyz')


# ----------------------------------------------------------------------------------------------
# axis-angle and the rotation vector
# ----------------------------------------------------------------------------------------------

def test_axis_angle_against_scipy(rand):
    S, M, _ = rand
    rng = np.random.default_rng(11)
    axis = rng.standard_normal((N, 3)) * rng.uniform(0.1, 10.0, (N, 1))  # not unit length
    angle = rng.uniform(-2 * np.pi, 2 * np.pi, N)
    unit = axis / np.linalg.norm(axis, axis=1, keepdims=True)
    ref = Rotation.from_rotvec(unit * angle[:, None]).as_matrix()
    assert np.abs(rot.axis_angle_to_matrix(axis, angle) - ref).max() < TOL
    ax, an = rot.matrix_to_axis_angle(M)
    assert an.min() >= 0.0 and an.max() <= np.pi
    assert np.abs(np.linalg.norm(ax, axis=1) - 1).max() < TOL
    assert np.abs(ax * an[:, None] - S.as_rotvec()).max() < TOL
    assert np.abs(rot.axis_angle_to_matrix(ax, an) - M).max() < TOL
    # (8.12)-(8.13) literally, where they are well conditioned (theta away from 0 and pi)
    ok = (an > 0.1) & (an < np.pi - 0.1)
    th_813 = np.arccos((np.trace(M, axis1=1, axis2=2) - 1) / 2)
    r_812 = np.stack([M[:, 2, 1] - M[:, 1, 2], M[:, 0, 2] - M[:, 2, 0],
                      M[:, 1, 0] - M[:, 0, 1]], -1) / (2 * np.sin(th_813))[:, None]
    assert np.abs(an[ok] - th_813[ok]).max() < 1e-12
    assert np.abs(ax[ok] - r_812[ok]).max() < 1e-12


def test_rotation_vector_against_scipy(rand):
    S, M, _ = rand
    assert np.abs(rot.rotation_vector(M) - S.as_rotvec()).max() < TOL
    rng = np.random.default_rng(5)
    rv = rng.standard_normal((N, 3)) * rng.uniform(0, 3 * np.pi, (N, 1)) / np.sqrt(3)
    assert np.abs(rot.rotation_from_vector(rv) - Rotation.from_rotvec(rv).as_matrix()).max() \
        < TOL
    assert rot.rotation_vector(M[0]).shape == (3,)


@pytest.mark.parametrize('axis', EDGE_AXES)
def test_axis_angle_edge_cases(axis):
    # exactly pi: r and -r are the same rotation, either may come back
    half_turns = (Rotation.from_rotvec(np.pi * axis).as_matrix(),
                  2 * np.outer(axis, axis) - np.eye(3))       # the closed form at pi
    for R in half_turns:
        ax, an = rot.matrix_to_axis_angle(R)
        assert abs(an - np.pi) < 1e-15
        assert min(np.abs(ax - axis).max(), np.abs(ax + axis).max()) < TOL
        assert np.abs(rot.axis_angle_to_matrix(ax, an) - R).max() < TOL
        assert np.abs(rot.rotation_from_vector(rot.rotation_vector(R)) - R).max() < TOL
    # just below pi the sign of the axis is fixed by the skew part: r theta is continuous
    for th in (np.pi - 1e-6, np.pi - 1e-9, np.pi - 1e-12):
        R = Rotation.from_rotvec(th * axis).as_matrix()
        rv = rot.rotation_vector(R)
        # the axis is taken from the symmetric part, the sign from the skew part
        assert np.abs(rv - th * axis).max() < TOL
        assert np.abs(rv - Rotation.from_matrix(R).as_rotvec()).max() < TOL
    # tiny angles: the rotation vector is accurate to relative rounding; the axis direction
    # is only determined to about 1e-16 / theta, so it is checked at that level
    for th in (1e-10, 1e-13):
        R = Rotation.from_rotvec(th * axis).as_matrix()
        rv = rot.rotation_vector(R)
        assert np.abs(rv - th * axis).max() < 1e-9 * th
        ax, an = rot.matrix_to_axis_angle(R)
        assert abs(an - th) < 1e-9 * th and np.abs(ax - axis).max() < 1e-15 / th
        assert np.abs(rot.rotation_from_vector(th * axis) - R).max() < 1e-16
        assert np.abs(rot.axis_angle_to_matrix(axis, th) - R).max() < 1e-16


def test_small_rotation_vectors_to_rounding():
    # 1e-8 .. 0.1 rad, where series cut-offs would show: one vector and a stack, against scipy
    rng = np.random.default_rng(8)
    d = rng.standard_normal((200, 3))
    rv = d / np.linalg.norm(d, axis=1, keepdims=True) * np.logspace(-8, -1, 200)[:, None]
    ref = Rotation.from_rotvec(rv).as_matrix()
    assert np.abs(rot.rotation_from_vector(rv) - ref).max() < 1e-15
    for v, R in zip(rv, ref):
        assert np.abs(rot.rotation_from_vector(v) - R).max() < 1e-15
        assert np.abs(rot.rotation_vector(R) - v).max() < 1e-15


def test_axis_angle_identity_and_zero_axis():
    ax, an = rot.matrix_to_axis_angle(np.eye(3))
    assert an == 0.0 and ax.tolist() == [1.0, 0.0, 0.0]        # documented choice
    assert rot.rotation_vector(np.eye(3)).tolist() == [0.0, 0.0, 0.0]
    assert np.array_equal(rot.rotation_from_vector(np.zeros(3)), np.eye(3))
    assert np.array_equal(rot.axis_angle_to_matrix(np.zeros(3), 0.0), np.eye(3))
    with pytest.raises(InputError, match='axis has norm 0 with a nonzero angle'):
        rot.axis_angle_to_matrix([0.0, 0.0, 0.0], 0.5)
    with pytest.raises(InputError, match='axis has norm'):
        rot.quat_from_axis_angle([0.0, 0.0, 0.0], 0.5)
    with pytest.raises(DimensionError, match=r'angle has shape \(2,\).*axis \(3, 3\)'):
        rot.axis_angle_to_matrix(np.eye(3), [0.1, 0.2])
    with pytest.raises(InputError, match='angle must be finite'):
        rot.axis_angle_to_matrix([1.0, 0.0, 0.0], np.nan)
    # scalar angle with a stack of axes and a stack of angles with one axis
    assert rot.axis_angle_to_matrix(np.eye(3), 0.3).shape == (3, 3, 3)
    assert np.abs(rot.axis_angle_to_matrix([0, 0, 1], [0.1, 0.2]) - rot.rot_z([0.1, 0.2])).max() \
        < TOL


# ----------------------------------------------------------------------------------------------
# quaternions
# ----------------------------------------------------------------------------------------------

def test_quat_from_matrix_against_scipy(rand):
    _, M, q_ref = rand
    q = rot.quat_from_matrix(M)
    assert q.shape == (N, 4) and q[:, 0].min() >= 0.0
    assert np.abs(q - q_ref).max() < TOL
    assert np.abs(rot.quat_to_matrix(q_ref) - M).max() < TOL
    assert rot.quat_from_matrix(M[0]).shape == (4,)


@pytest.mark.parametrize('axis', EDGE_AXES)
def test_quat_edge_cases(axis):
    for th in (np.pi, np.pi - 1e-9, 1e-10, 0.0):
        S = Rotation.from_rotvec(th * axis)
        q = rot.quat_from_matrix(S.as_matrix())
        ref = S.as_quat(canonical=True)[[3, 0, 1, 2]]
        if th == np.pi:
            assert same_rotation_quat(q, ref) < TOL          # w = 0: sign not defined
        else:
            assert np.abs(q - ref).max() < TOL
        assert q[0] >= 0.0 and abs(np.linalg.norm(q) - 1) < 1e-15
        assert np.abs(rot.quat_to_matrix(q) - S.as_matrix()).max() < TOL


def test_notes_quaternion_formula_erratum():
    # (8.23)-(8.26) literally: a zero quaternion at pi about (1, 1, 0)/sqrt 2, and lost digits
    # when a component is small (sqrt of a rounded small number); Shepperd keeps full precision
    R = 2 * np.outer(EDGE_AXES[3], EDGE_AXES[3]) - np.eye(3)
    assert np.abs(rot.quat_from_matrix_notes(R)).max() == 0.0
    rng = np.random.default_rng(4)
    q_true = rot.quat_normalize(np.column_stack([rng.uniform(0.1, 1, 500),
                                                 rng.uniform(-1, 1, (500, 2)),
                                                 rng.uniform(-1e-7, 1e-7, 500)]))
    M = rot.quat_to_matrix(q_true)
    err_notes = np.abs(rot.quat_from_matrix_notes(M) - q_true).max()
    err_shepperd = np.abs(rot.quat_from_matrix(M) - q_true).max()
    assert err_shepperd < 1e-15 and err_notes > 1e-10


def test_quat_algebra_against_scipy(rand):
    S, M, q = rand
    h = N // 2
    prod = rot.quat_multiply(q[:h], q[h:])
    ref = (S[:h] * S[h:]).as_quat()[:, [3, 0, 1, 2]]
    assert same_rotation_quat(prod, ref) < TOL
    assert np.abs(rot.quat_to_matrix(prod) - M[:h] @ M[h:]).max() < TOL
    # the Hamilton product of the basis: i j = k, j k = i, k i = j, i i = -1
    one, i, j, k = np.eye(4)
    assert np.array_equal(rot.quat_multiply(i, j), k)
    assert np.array_equal(rot.quat_multiply(j, k), i)
    assert np.array_equal(rot.quat_multiply(k, i), j)
    assert np.array_equal(rot.quat_multiply(i, i), -one)
    assert np.abs(rot.quat_to_matrix(rot.quat_conjugate(q)) - S.inv().as_matrix()).max() < TOL
    assert np.abs(rot.quat_multiply(q, rot.quat_conjugate(q)) - one).max() < TOL
    assert rot.quat_multiply(q[0], q[:3]).shape == (3, 4)


def test_quat_rotate_against_scipy(rand):
    S, M, q = rand
    v = np.random.default_rng(9).standard_normal((N, 3))
    assert np.abs(rot.quat_rotate(q, v) - S.apply(v)).max() < TOL
    assert np.abs(rot.quat_rotate(q[0], v) - S[0].apply(v)).max() < TOL       # one q, n v
    assert np.abs(rot.quat_rotate(q, v[0]) - S.apply(v[0])).max() < TOL       # n q, one v
    assert rot.quat_rotate(q[0], v[0]).shape == (3,)
    with pytest.raises(DimensionError, match=r'q has shape \(3, 4\) and v \(2, 3\)'):
        rot.quat_rotate(q[:3], v[:2])


def test_quat_axis_angle_against_scipy():
    rng = np.random.default_rng(21)
    axis = rng.standard_normal((N, 3))
    angle = rng.uniform(-2 * np.pi, 2 * np.pi, N)
    unit = axis / np.linalg.norm(axis, axis=1, keepdims=True)
    q = rot.quat_from_axis_angle(axis, angle)
    # the definition (cos, sin r) of 1.1.5, not sign-canonicalised
    assert np.abs(q[:, 0] - np.cos(angle / 2)).max() < TOL
    ref = Rotation.from_rotvec(unit * angle[:, None]).as_quat()[:, [3, 0, 1, 2]]
    assert same_rotation_quat(q, ref) < TOL
    ax, an = rot.quat_to_axis_angle(q)
    assert an.min() >= 0 and an.max() <= np.pi
    ref_rv = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_rotvec()
    assert np.abs(ax * an[:, None] - ref_rv).max() < TOL
    ax0, an0 = rot.quat_to_axis_angle([1.0, 0.0, 0.0, 0.0])
    assert an0 == 0.0 and ax0.tolist() == [1.0, 0.0, 0.0]


def test_quat_normalize_and_unit_checks():
    q = rot.quat_normalize([[0.0, 0.0, 3.0, 4.0], [2.0, 0.0, 0.0, 0.0]])
    assert np.abs(q - [[0, 0, 0.6, 0.8], [1, 0, 0, 0]]).max() < TOL
    with pytest.raises(InputError, match='q has norm 0; a zero quaternion'):
        rot.quat_normalize([0.0, 0.0, 0.0, 0.0])
    with pytest.raises(DimensionError, match=r'q has shape \(3,\)'):
        rot.quat_normalize([1.0, 0.0, 0.0])
    # rotation-valued functions renormalise rounding but reject a far-from-unit quaternion
    assert np.abs(rot.quat_to_matrix([1 + 1e-4, 0, 0, 0]) - np.eye(3)).max() < TOL
    with pytest.raises(InputError, match='q has norm 2; expected a unit quaternion'):
        rot.quat_to_matrix([2.0, 0.0, 0.0, 0.0])
    with pytest.raises(InputError, match='q0 has norm 0'):
        rot.slerp([0.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0], 0.5)
    with pytest.raises(InputError, match='q must be finite'):
        rot.quat_rotate([np.nan, 0, 0, 0], [1.0, 0.0, 0.0])


def test_xyzw_boundary_helpers(rand):
    S, _, q = rand
    assert np.array_equal(rot.quat_to_xyzw(q), S.as_quat(canonical=True))
    assert np.array_equal(rot.quat_from_xyzw(S.as_quat(canonical=True)), q)
    assert np.array_equal(rot.quat_from_xyzw(rot.quat_to_xyzw(q[0])), q[0])
    with pytest.raises(DimensionError, match=r'q has shape \(3,\).*\(x, y, z, w\)'):
        rot.quat_from_xyzw([0.0, 0.0, 1.0])


def test_yaw_helpers_against_scipy(rand):
    S, M, q = rand
    yaw = rot.yaw_from_quat(q)
    ref = S.as_euler('ZYX')[:, 0]       # away from pitch = +-pi/2 for random rotations
    assert np.abs(wrap(yaw - ref)).max() < TOL
    assert abs(rot.yaw_from_quat(q[3]) - yaw[3]) < ULP
    psi = np.linspace(-7, 7, 57)
    qz = rot.quat_from_yaw(psi)
    assert np.abs(rot.quat_to_matrix(qz) - Rotation.from_euler('z', psi[:, None]).as_matrix()) \
        .max() < TOL
    assert np.abs(wrap(rot.yaw_from_quat(qz) - psi)).max() < TOL
    assert np.array_equal(rot.quat_from_yaw(float(psi[5])), qz[5])
    with pytest.raises(InputError, match='yaw must be finite'):
        rot.quat_from_yaw(np.nan)


# ----------------------------------------------------------------------------------------------
# SLERP (8.27), corrected
# ----------------------------------------------------------------------------------------------

def _angle_between(qa, qb):
    """Rotation angle between two orientations given as (w, x, y, z) quaternions (stacks)."""
    d = np.abs(np.sum(qa * qb, axis=-1))
    return 2 * np.arccos(np.clip(d, -1, 1))


def test_slerp_against_scipy(rand):
    _, _, q = rand
    s = np.linspace(0.0, 1.0, 11)
    for n in range(100):
        q0, q1 = q[2 * n], q[2 * n + 1]
        ours = rot.slerp(q0, q1, s)
        key = Rotation.from_quat(np.stack([q0, q1])[:, [1, 2, 3, 0]])
        ref = Slerp([0.0, 1.0], key)(s).as_matrix()
        assert np.abs(rot.quat_to_matrix(ours) - ref).max() < TOL
        assert np.abs(np.linalg.norm(ours, axis=1) - 1).max() < 1e-15


def test_slerp_endpoints_rate_and_short_way():
    q0 = rot.quat_from_axis_angle([1.0, 2.0, 3.0], 0.4)
    q1 = rot.quat_from_axis_angle([-1.0, 0.5, 0.2], 2.0)
    assert np.abs(rot.slerp(q0, q1, 0.0) - q0).max() < TOL
    assert np.abs(rot.slerp(q0, q1, 1.0) - q1).max() < TOL
    assert rot.slerp(q0, q1, 0.3).shape == (4,)
    s = np.linspace(0.0, 1.0, 51)
    path = rot.slerp(q0, q1, s)
    assert path.shape == (51, 4)
    # constant angular rate: equal steps, and the angle from q0 grows linearly in s
    steps = _angle_between(path[1:], path[:-1])
    total = _angle_between(q0, q1)
    assert np.abs(steps - total / 50).max() < 1e-7   # arccos of a dot near 1: ~1e-8 rounding
    assert np.abs(_angle_between(path, q0) - s * total).max() < 1e-7
    # the short way: -q1 is the same orientation; the path is the same and never exceeds pi
    assert same_rotation_quat(rot.slerp(q0, -q1, s), path) < TOL
    qa = rot.quat_from_axis_angle([0, 0, 1], 0.1)
    qb = rot.quat_from_axis_angle([0, 0, 1], 2 * np.pi - 0.1)  # = -0.1 about z, qa.qb < 0
    assert float(qa @ qb) < 0
    mid = rot.slerp(qa, qb, 0.5)
    assert same_rotation_quat(mid, [1.0, 0.0, 0.0, 0.0]) < TOL          # through identity


def test_slerp_tiny_angle_fallback():
    q0 = rot.quat_from_axis_angle([0.3, -0.2, 0.9], 1.0)
    # exactly equal: 0/0 in (8.27) as printed; normalised lerp gives q0
    out = rot.slerp(q0, q0, np.linspace(0, 1, 5))
    assert np.all(np.isfinite(out)) and np.abs(out - q0).max() < TOL
    for dth in (1e-7, 1e-9, 1e-12):      # below and above SLERP_EPS (1e-8)
        q1 = rot.quat_multiply(rot.quat_from_axis_angle([0, 0, 1], dth), q0)
        out = rot.slerp(q0, q1, 0.5)
        ref = rot.quat_multiply(rot.quat_from_axis_angle([0, 0, 1], dth / 2), q0)
        assert np.abs(out - ref).max() < 1e-15 and abs(np.linalg.norm(out) - 1) < 1e-15


def test_slerp_bad_inputs():
    q = [1.0, 0.0, 0.0, 0.0]
    with pytest.raises(InputError, match=r's must lie in \[0, 1\]; got 1.5'):
        rot.slerp(q, q, 1.5)
    with pytest.raises(InputError, match=r's must lie in \[0, 1\]; got -0.1'):
        rot.slerp(q, q, [0.0, -0.1])
    with pytest.raises(InputError, match='s must be finite'):
        rot.slerp(q, q, np.nan)
    with pytest.raises(DimensionError, match=r'q1 has shape \(2, 4\)'):
        rot.slerp(q, [q, q], 0.5)
    assert np.array_equal(rot.slerp(q, q, 1 + 1e-15), np.array(q))   # rounding is clipped


# ----------------------------------------------------------------------------------------------
# homogeneous transforms
# ----------------------------------------------------------------------------------------------

def _random_transforms(n, seed):
    rng = np.random.default_rng(seed)
    Rs = Rotation.random(n, random_state=seed).as_matrix()
    return [rot.make_transform(R, p) for R, p in zip(Rs, rng.uniform(-2, 2, (n, 3)))]


def test_transforms_compose_inverse_points():
    Ts = _random_transforms(150, 31)
    rng = np.random.default_rng(32)
    pts = rng.standard_normal((20, 3))
    for A, B, C in zip(Ts[0::3], Ts[1::3], Ts[2::3]):
        assert np.abs(rot.compose(A, B, C) - A @ B @ C).max() < TOL                     # (7.7)
        assert np.abs(rot.compose(rot.compose(A, B), C) - rot.compose(A, rot.compose(B, C))) \
            .max() < TOL                                                                # (7.5)
        assert np.abs(rot.inverse_transform(A) - np.linalg.inv(A)).max() < TOL         # (7.4)
        assert np.abs(rot.compose(A, rot.inverse_transform(A)) - np.eye(4)).max() < TOL
        ref = Rotation.from_matrix(A[:3, :3]).apply(pts) + A[:3, 3]
        assert np.abs(rot.transform_points(A, pts) - ref).max() < TOL
        assert np.abs(rot.transform_points(A, pts[0]) - ref[0]).max() < TOL
        assert np.array_equal(rot.transform_rotation(A), A[:3, :3])
        assert np.array_equal(rot.transform_translation(A), A[:3, 3])
    A, B = Ts[0], Ts[1]
    assert np.abs(rot.compose(A, B) - rot.compose(B, A)).max() > 1e-3                  # (7.6)
    assert np.array_equal(rot.compose(), np.eye(4))
    assert np.array_equal(rot.compose(A), A)
    assert np.array_equal(rot.make_transform(), np.eye(4))


def test_transform_bad_inputs():
    with pytest.raises(InputError, match=r'R has det = -1'):
        rot.make_transform(np.diag([1.0, 1.0, -1.0]))
    with pytest.raises(DimensionError, match=r'p has shape \(2,\)'):
        rot.make_transform(p=[1.0, 2.0])
    with pytest.raises(DimensionError, match=r'R has shape \(2, 3, 3\); expected \(3, 3\)'):
        rot.make_transform(np.stack([np.eye(3)] * 2))
    bad = np.eye(4)
    bad[3, 0] = 0.5
    with pytest.raises(InputError, match=r'Ts\[1\] has bottom row \[0.5, 0.0, 0.0, 1.0\]'):
        rot.compose(np.eye(4), bad)
    with pytest.raises(DimensionError, match=r'T has shape \(3, 3\); expected \(4, 4\)'):
        rot.inverse_transform(np.eye(3))
    sheared = np.eye(4)
    sheared[0, 1] = 0.1
    with pytest.raises(InputError, match=r'T\[:3, :3\] is not orthonormal'):
        rot.inverse_transform(sheared)
    with pytest.raises(InputError, match=r'T\[:3, :3\] is not orthonormal'):
        rot.validate_transform(sheared)
    with pytest.raises(DimensionError, match=r'pts has shape \(4,\)'):
        rot.transform_points(np.eye(4), [1.0, 2.0, 3.0, 1.0])


# ----------------------------------------------------------------------------------------------
# orientation error (8.14)-(8.21)
# ----------------------------------------------------------------------------------------------

def test_orientation_error_methods_identical_and_match_scipy(rand):
    S, M, _ = rand
    idx = np.random.default_rng(41).permutation(N)
    S_act = S[idx]
    rv = (S * S_act.inv()).as_rotvec()                          # R_ref R_act^T (8.15)
    th = np.linalg.norm(rv, axis=1)
    e_ref = rv / th[:, None] * np.sin(th)[:, None]
    # (8.19)-(8.21) from the frame axes mapped by scipy
    dots = np.stack([np.sum(S_act.apply(e) * S.apply(e), axis=1) for e in np.eye(3)], 1)
    for n in range(3000):       # per-call API: 3000 pairs keep the file fast
        aa = rot.orientation_error(M[n], M[idx[n]])
        cr = rot.orientation_error(M[n], M[idx[n]], method='cross')
        # r sin(theta) (8.14) equals the cross-product form (8.18) exactly, not to first
        # order: only rounding differs
        assert np.abs(aa.e - cr.e).max() < 1e-15
        assert abs(aa.theta - th[n]) < TOL and abs(cr.theta - th[n]) < TOL
        assert np.abs(aa.e - e_ref[n]).max() < TOL
        assert aa.valid is bool(th[n] < np.pi / 2)
        assert cr.valid is bool(dots[n].min() >= 0)
        assert (cr.reason == '') is cr.valid and (aa.reason == '') is aa.valid


def test_orientation_error_small_is_rotation_vector():
    R_act = Rotation.from_rotvec([0.3, -1.0, 2.0]).as_matrix()
    rng = np.random.default_rng(42)
    for _ in range(100):
        d = 1e-3 * rng.standard_normal(3)               # world-frame perturbation
        R_ref = rot.rotation_from_vector(d) @ R_act
        for method in ('axis_angle', 'cross'):
            err = rot.orientation_error(R_ref, R_act, method)
            assert err.valid
            th = np.linalg.norm(d)
            # e = r sin(theta) = d (1 - theta^2 / 6 + ...)
            assert np.abs(err.e - d).max() <= th ** 3 / 6 + 1e-15


def test_orientation_error_validity_reasons():
    I3 = np.eye(3)
    # theta = 100 deg about (1, 1, 1): (8.14) violated, yet (8.19)-(8.21) all hold (they allow
    # up to 2 pi / 3 about such an axis)
    R = rot.axis_angle_to_matrix([1.0, 1.0, 1.0], np.deg2rad(100))
    aa = rot.orientation_error(R, I3)
    cr = rot.orientation_error(R, I3, method='cross')
    assert not aa.valid and 'theta = 1.74533 rad >= pi/2' in aa.reason and '(8.14)' in aa.reason
    assert cr.valid and cr.reason == ''
    assert np.abs(aa.e - cr.e).max() < 1e-15
    # 100 deg about z: n and s flip sign, a does not
    cr = rot.orientation_error(rot.rot_z(np.deg2rad(100)), I3, method='cross')
    assert not cr.valid
    assert '(8.19)' in cr.reason and '(8.20)' in cr.reason and '(8.21)' not in cr.reason
    cr = rot.orientation_error(rot.rot_x(2.0), I3, method='cross')
    assert '(8.20)' in cr.reason and '(8.21)' in cr.reason and '(8.19)' not in cr.reason
    # beyond 2 pi / 3 the conditions (8.19)-(8.21) can never all hold
    rng = np.random.default_rng(43)
    for axis in rng.standard_normal((200, 3)):
        R = rot.axis_angle_to_matrix(axis, rng.uniform(2 * np.pi / 3 + 1e-6, np.pi))
        assert not rot.orientation_error(R, I3, 'cross').valid
    # theta = pi: the error vanishes although the orientations are opposite; flagged invalid
    err = rot.orientation_error(rot.rot_y(np.pi), I3)
    assert not err.valid and np.abs(err.e).max() < 1e-15
    # identity
    err = rot.orientation_error(I3, I3)
    assert err.valid and err.theta == 0.0 and np.array_equal(err.e, np.zeros(3))


def test_orientation_error_bad_inputs():
    with pytest.raises(InputError, match="method must be 'axis_angle' or 'cross'; got 'quat'"):
        rot.orientation_error(np.eye(3), np.eye(3), method='quat')
    with pytest.raises(InputError, match='R_act is not orthonormal'):
        rot.orientation_error(np.eye(3), 2 * np.eye(3))
    with pytest.raises(DimensionError, match=r'R_ref has shape \(2, 3, 3\); expected \(3, 3\)'):
        rot.orientation_error(np.stack([np.eye(3)] * 2), np.eye(3))
    with pytest.raises(InputError, match='R_ref must be finite'):
        rot.orientation_error(np.full((3, 3), np.nan), np.eye(3))


# ----------------------------------------------------------------------------------------------
# one item (the scalar fast path, plain floats) against a stack (the numpy path)
# ----------------------------------------------------------------------------------------------

ULP = 2e-15   # the two paths evaluate the same formulas in a different order: a few ulp apart


def _edge_matrices():
    Ms = [np.eye(3)]
    for axis in EDGE_AXES:
        for th in (np.pi, np.pi - 1e-9, 1e-10, 0.7):
            Ms.append(Rotation.from_rotvec(th * axis).as_matrix())
        Ms.append(2 * np.outer(axis, axis) - np.eye(3))
    for seq in SEQS:
        for mid in ((0.0, np.pi) if seq in PROPER else (np.pi / 2, -np.pi / 2)):
            Ms.append(rot.euler_to_matrix([0.4, mid, -1.3], seq))
            Ms.append(rot.euler_to_matrix([0.4, mid, -1.3], seq, extrinsic=True))
    return np.stack(Ms)


def test_single_item_path_matches_stack_path(rand):
    _, M, q = rand
    Ms = np.concatenate([M[:300], _edge_matrices()])
    qs = rot.quat_from_matrix(Ms)
    ax, an = rot.matrix_to_axis_angle(Ms)
    rvs = rot.rotation_vector(Ms)
    rng = np.random.default_rng(51)
    vs = rng.standard_normal((len(Ms), 3))
    for n, R in enumerate(Ms):
        assert np.abs(rot.quat_from_matrix(R) - qs[n]).max() < ULP
        a1, t1 = rot.matrix_to_axis_angle(R)
        assert isinstance(t1, float) and abs(t1 - an[n]) < ULP
        # the axis of a tiny angle is only defined to ~1e-16 / theta; at the identity both
        # paths return (1, 0, 0)
        ax_tol = ULP if an[n] > 1e-6 else (1e-15 / an[n] if an[n] > 0 else 0.0)
        assert np.abs(a1 - ax[n]).max() <= ax_tol
        assert np.abs(rot.rotation_vector(R) - rvs[n]).max() < ULP
        assert np.abs(rot.rotation_from_vector(rvs[n])
                      - rot.rotation_from_vector(rvs[n:n + 1])).max() < ULP
        assert np.abs(rot.axis_angle_to_matrix(ax[n], an[n])
                      - rot.axis_angle_to_matrix(ax[n:n + 1], an[n:n + 1])).max() < ULP
        assert np.abs(rot.quat_to_matrix(qs[n]) - rot.quat_to_matrix(qs[n:n + 1])).max() < ULP
        assert np.abs(rot.quat_rotate(qs[n], vs[n]) - rot.quat_rotate(qs[n:n + 1], vs[n:n + 1])
                      ).max() < ULP
        assert np.abs(rot.quat_multiply(qs[n], qs[-n]) - rot.quat_multiply(qs[n:n + 1], qs[-n])
                      ).max() < ULP
        assert np.abs(rot.quat_from_axis_angle(ax[n], an[n])
                      - rot.quat_from_axis_angle(ax[n:n + 1], an[n:n + 1])).max() < ULP
        a2, t2 = rot.quat_to_axis_angle(-qs[n])
        a3, t3 = rot.quat_to_axis_angle(-qs[n:n + 1])
        assert abs(t2 - an[n]) < ULP and abs(t2 - t3[0]) < ULP
        assert np.abs(a2 * t2 - a3[0] * t3[0]).max() < ULP
        assert np.abs(rot.axis_angle_to_matrix(a2, t2) - R).max() < TOL
        assert np.abs(rot.skew(vs[n]) - rot.skew(vs[n:n + 1])).max() == 0.0
    for seq in SEQS:
        for extrinsic in (False, True):
            res = rot.matrix_to_euler(Ms, seq, extrinsic)
            for n in range(0, len(Ms), 3):
                one = rot.matrix_to_euler(Ms[n], seq, extrinsic)
                assert one.gimbal_lock is bool(res.gimbal_lock[n])
                assert np.abs(wrap(one.angles - res.angles[n])).max() < 1e-14
                assert np.abs(rot.euler_to_matrix(one.angles, seq, extrinsic)
                              - rot.euler_to_matrix(one.angles[None], seq, extrinsic)).max() < ULP
    a = rng.uniform(-7, 7, 50)
    for fn in (rot.rot_x, rot.rot_y, rot.rot_z):
        stack = fn(a)
        for n, x in enumerate(a):
            assert np.abs(fn(x) - stack[n]).max() < ULP
            assert np.abs(fn(np.float32(x)) - fn(float(np.float32(x)))).max() == 0.0
    T = rot.make_transform(M[7], [0.1, -2.0, 3.0])
    for p in vs[:50]:
        assert np.abs(rot.transform_points(T, p) - rot.transform_points(T, p[None])[0]).max() \
            < ULP
    s = np.linspace(0, 1, 21)
    for qa, qb in zip(q[:40], q[40:80]):
        path = rot.slerp(qa, qb, s)
        for k, sk in enumerate(s):
            assert np.abs(rot.slerp(qa, qb, float(sk)) - path[k]).max() < ULP

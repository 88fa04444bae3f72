"""The compiled endpoint kernels (robolab_ros.control.endpoint_kernels) against independent
references: the DLS inverse J^T (J J^T + lambda I)^-1 (4.13) and the projector
I - pinv(J) J (5.1) from numpy's pseudo-inverse, the dynamic projector (6.12) of
task_dynamics (Cholesky of M and the SVD of the weighted Jacobian), pinocchio's RNEA, and the
manipulability gradient by central differences of sqrt(det(J J^T)); and the compile-once
contract (no new compilation on a tick, whatever the layout of the arrays).
"""

import numpy as np
import pinocchio as pin
import pytest

from robolab_ros.control import endpoint_kernels as k
from robolab_ros.control.endpoint_control import EndpointControlParams, EndpointController
from robolab_ros.errors import InputError
from robolab_ros.manipulator.inverses import DLSParams
from robolab_ros.manipulator.task_dynamics import dynamic_null_space_projector
from robolab_ros.manipulator.task_priority import manipulability_gradient
from robolab_ros.robots import IIWA_READY
from robolab_ros.trajectories.endpoint import CartesianReference

RNG = np.random.default_rng(11)
READY = np.array(IIWA_READY)
EMPTY = np.zeros(0)


def config(n, lower, upper, vmax=100.0, amax=1e6, eps=0.05, lam_max=0.01, **scal):
    """The kernels' configuration arrays with wide limits (nothing limited) by default."""
    six = np.ones((6, 6))
    six[k.FORCE_AXES] = 0.0
    joint = np.zeros((8, n))
    joint[k.POSTURE] = READY
    joint[k.MID] = 0.5 * (lower + upper)
    joint[k.LIMIT_WEIGHT] = 1.0
    joint[k.VMAX], joint[k.AMAX], joint[k.BAND] = vmax, amax, 0.8 * vmax
    joint[k.LOWER], joint[k.UPPER] = lower, upper
    s = np.zeros(12)
    s[[k.NS_GAIN, k.NS_STIFFNESS, k.NS_DAMPING]] = 1.0
    s[[k.MAX_LINEAR, k.MAX_ANGULAR, k.MAX_FORCE, k.MAX_TORQUE]] = 1e9
    s[[k.LEAD, k.MAX_TICK]] = 1e9, 1.0
    s[k.DLS_EPSILON], s[k.DLS_LAMBDA_MAX] = eps, lam_max
    for name, v in scal.items():
        s[getattr(k, name)] = v
    return six, joint, s


def lam_of(J, eps, lam_max):
    """lambda of the notes' adaptive schedule from numpy's singular values."""
    s_min = np.linalg.svd(J, compute_uv=False)[-1]
    return lam_max * (1.0 - (s_min / eps) ** 2) if s_min < eps else 0.0


def state(iiwa, q):
    T, J = iiwa.endpoint_state(q)
    return np.array(T), np.array(J)


@pytest.mark.parametrize('eps', [1e-3, 0.5])         # undamped; damped (wide region)
@pytest.mark.parametrize('task', [k.TASK_NONE, k.TASK_POSTURE, k.TASK_JOINT_LIMITS])
def test_velocity_kernel_is_the_dls_inverse_plus_the_projected_task(iiwa, eps, task):
    q = iiwa.random_configuration(RNG)
    T, J = state(iiwa, q)
    twist_r = RNG.normal(size=6)
    six, joint, scal = config(7, iiwa.lower, iiwa.upper, eps=eps, lam_max=0.05)
    out = k.velocity_tick(J, T, T, q, np.zeros(7), twist_r, np.zeros(6), np.zeros(6), EMPTY,
                          six, joint, scal, task, False, False, EMPTY, EMPTY, 0.002)
    o_qdot, _, _, o_end = k.velocity_out(7)
    lam = lam_of(J, eps, 0.05)
    assert out[o_end] == pytest.approx(lam, abs=1e-14)
    assert out[o_end + 1] == pytest.approx(np.linalg.svd(J, compute_uv=False)[-1], rel=1e-12)
    g = {k.TASK_NONE: np.zeros(7), k.TASK_POSTURE: READY - q,
         k.TASK_JOINT_LIMITS: 0.5 * (iiwa.lower + iiwa.upper) - q}[task]
    ref = J.T @ np.linalg.solve(J @ J.T + lam * np.eye(6), twist_r) \
        + (np.eye(7) - np.linalg.pinv(J) @ J) @ g                          # (4.13), (5.1)
    np.testing.assert_allclose(out[o_qdot:o_qdot + 7], ref, atol=1e-9)
    assert out[o_end + 2] == 0 and out[o_end + 3] == k.OK


def test_velocity_kernel_limits_and_integrates(iiwa):
    """Uniform scaling to vmax, then to amax dt from the last command, then the integrated
    command within the lead of q (closed forms)."""
    q = iiwa.random_configuration(RNG)
    T, J = state(iiwa, q)
    xd = np.array([0.3, -0.2, 0.1, 0.5, 0.0, -0.4])
    six, joint, scal = config(7, iiwa.lower - 10, iiwa.upper + 10, vmax=0.05, amax=1.0,
                              LEAD=1e-4, MAX_TICK=0.01, NS_GAIN=0.0)
    prev = np.full(7, 0.01)
    out = k.velocity_tick(J, T, T, q, np.zeros(7), xd, np.zeros(6), np.zeros(6), EMPTY, six,
                          joint, scal, k.TASK_NONE, False, True, prev, q + 5e-5, 0.02)
    o_qdot, o_qc, o_copy, o_end = k.velocity_out(7)
    free = np.linalg.pinv(J) @ xd
    v = free / max(np.abs(free).max() / 0.05, 1.0)
    step = v - prev
    v = prev + step / max(np.abs(step).max() / 0.02, 1.0)
    np.testing.assert_allclose(out[o_qdot:o_qc], v, atol=1e-12)
    qc = np.clip(q + 5e-5 + v * 0.01, q - 1e-4, q + 1e-4)
    np.testing.assert_allclose(out[o_qc:o_copy], qc, atol=1e-15)
    np.testing.assert_array_equal(out[o_copy:o_end], out[o_qc:o_copy])
    assert int(out[o_end + 2]) == k.JOINT_VELOCITY | k.JOINT_ACCELERATION | k.COMMAND_LEAD


@pytest.mark.parametrize('rank_drop', [False, True])
@pytest.mark.parametrize('dynamics', [k.DYN_NONE, k.DYN_GRAVITY, k.DYN_FULL])
def test_torque_kernel_is_6_6_with_the_6_12_projector_and_pinocchio_rnea(iiwa, dynamics,
                                                                         rank_drop):
    q, qd = iiwa.random_configuration(RNG), RNG.normal(size=7) * 0.3
    T, J, jdq = iiwa.endpoint_state(q, qd)
    J = np.array(J)
    if rank_drop:
        J[5] = J[4]                       # rank 5: a two-dimensional null space
    M = iiwa.mass_matrix(q)
    T_ref = np.array(T)
    T_ref[:3, 3] += [0.01, -0.02, 0.005]
    tw_r, acc_r = RNG.normal(size=6), RNG.normal(size=6)
    six, joint, scal = config(7, iiwa.lower, iiwa.upper, NS_STIFFNESS=10.0, NS_DAMPING=5.0)
    six[k.STIFFNESS], six[k.DAMPING] = 500.0, 20.0
    m, d = iiwa.model, iiwa.data
    tau_dyn = {k.DYN_NONE: np.zeros(7), k.DYN_GRAVITY: iiwa.gravity(q),
               k.DYN_FULL: iiwa.nonlinear_effects(q, qd)}[dynamics]
    out = k.torque_tick(J, T, T_ref, q, qd, tw_r, acc_r, jdq, np.zeros(6), np.zeros(6), M,
                        tau_dyn, EMPTY, six, joint, scal, k.TASK_POSTURE, False, dynamics)
    o_end = k.torque_out(7)[1]
    e = np.concatenate([T_ref[:3, 3] - T[:3, 3], np.zeros(3)])    # same orientation
    F = 500.0 * e - 20.0 * (J @ qd - tw_r)                          # (6.7)
    tau = J.T @ F + dynamic_null_space_projector(J, M) @ (M @ (10.0 * (READY - q) - 5.0 * qd))
    lam = lam_of(J, 0.05, 0.01)
    if dynamics == k.DYN_FULL:
        qdd = J.T @ np.linalg.solve(J @ J.T + lam * np.eye(6), acc_r - jdq)   # (4.13)
        tau = tau + pin.rnea(m, d, q, qd, qdd)
    elif dynamics == k.DYN_GRAVITY:
        tau = tau + pin.computeGeneralizedGravity(m, d, q)
    np.testing.assert_allclose(out[12:o_end], tau, atol=1e-7 * np.abs(tau).max())
    np.testing.assert_allclose(out[:6], J @ qd, atol=1e-12)
    np.testing.assert_allclose(out[6:12], e, atol=1e-12)
    assert out[o_end] == pytest.approx(lam, abs=1e-12)


def test_torque_kernel_brakes_joints_beyond_the_band(iiwa):
    q = iiwa.random_configuration(RNG)
    T, J = state(iiwa, q)
    M = iiwa.mass_matrix(q)
    qd = np.array([0.0, 1.5, -1.0, 0.0, 0.0, 0.5, 0.0])
    six, joint, scal = config(7, iiwa.lower, iiwa.upper, vmax=1.0, NS_STIFFNESS=0.0,
                              NS_DAMPING=0.0, SPEED_DAMPING=50.0)
    six[k.STIFFNESS] = six[k.DAMPING] = 0.0
    out = k.torque_tick(J, T, T, q, qd, np.zeros(6), np.zeros(6), np.zeros(6), np.zeros(6),
                        np.zeros(6), M, np.zeros(7), EMPTY, six, joint, scal, k.TASK_NONE,
                        False, k.DYN_NONE)
    over = qd - np.clip(qd, -0.8, 0.8)
    np.testing.assert_allclose(out[12:19], -M @ (50.0 * over), atol=1e-10)
    assert int(out[k.torque_out(7)[1] + 2]) == k.JOINT_VELOCITY


@pytest.mark.parametrize('closed_form', [False, True])
def test_manipulability_gradient_matches_central_differences(iiwa, closed_form):
    for _ in range(5):
        q = iiwa.random_configuration(RNG)
        J = np.array(iiwa.jacobian(q))
        U, s, Vt = np.linalg.svd(J, full_matrices=False)
        hess = EMPTY if closed_form else iiwa._kinematic_hessian_flat(q)
        got = k.manipulability_gradient(J, U, s, Vt, np.ascontiguousarray(hess))
        ref = manipulability_gradient(iiwa.jacobian, q, h=1e-6)
        np.testing.assert_allclose(got, ref, atol=1e-7)


def test_kernels_never_compile_on_a_tick(iiwa):
    """One compiled version each, whatever the inputs' layout or writability (read-only
    states straight from a message buffer, strided views, lists)."""
    ctrl = EndpointController(iiwa, EndpointControlParams(
        mode='endpoint_force', interface='velocity', kp=[5.0] * 6, stiffness=[100.0] * 6,
        damping=[10.0] * 6, force_gain=[0.002] * 6, force_damping=[1.0] * 6,
        force_axes=[False, False, True, False, False, False], posture=READY,
        max_joint_velocity=[1.5] * 7, null_space_task='manipulability'))
    q = np.frombuffer(READY.tobytes())                 # read-only
    assert not q.flags.writeable
    qd = np.zeros(14)[::2]                             # strided
    ref = CartesianReference.hold(iiwa.fk(READY))
    for _ in range(3):
        ctrl.update(q, qd, 0.002, ref, [0.0, 0.0, -5.0, 0.0, 0.0, 0.0], np.zeros(6))
    assert len(k.velocity_tick.signatures) == 1 and len(k.torque_tick.signatures) == 1


def test_controller_raises_the_kernels_statuses_with_their_messages(iiwa):
    base = dict(mode='endpoint_position', interface='effort', kp=[5.0] * 6,
                stiffness=[100.0] * 6, damping=[10.0] * 6, force_gain=[1.0] * 6,
                force_damping=[1.0] * 6, force_axes=[False] * 6, posture=READY,
                max_joint_velocity=[1.5] * 7, dynamics='full')
    ctrl = EndpointController(iiwa, EndpointControlParams(**base))
    q_sing = np.zeros(7)                     # the arm straight up: J loses rank
    ref = CartesianReference.hold(iiwa.fk(q_sing))
    with pytest.raises(InputError, match='qd must be finite'):
        ctrl.update(READY, [0.0, np.nan, 0, 0, 0, 0, 0], 0.002, ref)
    with pytest.raises(InputError, match='wrench_meas must be finite'):
        ctrl.update(READY, np.zeros(7), 0.002, ref, np.zeros(6), [np.inf] + [0.0] * 5)
    ctrl.update(q_sing, np.zeros(7), 0.002, ref)           # damped: fine
    stiff = EndpointController(iiwa, EndpointControlParams(
        **base, dls=DLSParams(epsilon=0.05, lambda_max=0.0)))
    with pytest.raises(InputError, match='J is singular .* lambda_max is 0'):
        stiff.update(q_sing, np.zeros(7), 0.002, ref)

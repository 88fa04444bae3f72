"""Jacobian inverses (4.10)-(4.15) and kinematic task priority (5.1)."""

import numpy as np
import pytest

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.manipulator.dh import iiwa_dh_chain
from robolab_ros.manipulator.inverses import (DLSParams, SingularJacobianError,
                                              adaptive_damping, condition_number, dls_inverse,
                                              dls_solve, manipulability, pinv_tall, pinv_wide,
                                              pseudo_inverse, thin_svd)
from robolab_ros.manipulator.planar import planar_elbow, planar_jacobian
from robolab_ros.manipulator.task_priority import (elbow_null_velocity,
                                                   joint_limit_avoidance_velocity,
                                                   joint_limit_cost, manipulability_gradient,
                                                   manipulability_gradient_serial,
                                                   null_space_projector, prioritized_velocity,
                                                   task_priority_velocity)

RNG = np.random.default_rng(42)


def test_doctests():
    import doctest
    from robolab_ros.manipulator import inverses
    result = doctest.testmod(inverses, raise_on_error=False)
    assert result.attempted >= 4 and result.failed == 0


@pytest.fixture(scope='module')
def chain():
    return iiwa_dh_chain()


def test_pinv_wide_and_tall_match_numpy():
    wide = RNG.normal(size=(3, 7))
    tall = RNG.normal(size=(7, 3))
    np.testing.assert_allclose(pinv_wide(wide), np.linalg.pinv(wide), atol=1e-12)
    np.testing.assert_allclose(pinv_tall(tall), np.linalg.pinv(tall), atol=1e-12)
    np.testing.assert_allclose(wide @ pinv_wide(wide), np.eye(3), atol=1e-12)
    np.testing.assert_allclose(pinv_tall(tall) @ tall, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(pseudo_inverse(wide), pinv_wide(wide))
    np.testing.assert_allclose(pseudo_inverse(tall), pinv_tall(tall))
    sq = RNG.normal(size=(4, 4))
    np.testing.assert_allclose(pseudo_inverse(sq), np.linalg.inv(sq), atol=1e-10)
    with pytest.raises(InputError, match='pinv_tall'):
        pinv_wide(tall)
    with pytest.raises(InputError, match='pinv_wide'):
        pinv_tall(wide)


def test_exact_inverse_refuses_a_singular_jacobian():
    J = planar_jacobian([0.3, 0.0])  # stretched arm: rank 1
    with pytest.raises(SingularJacobianError, match='lost rank'):
        pseudo_inverse(J)
    assert np.isfinite(dls_inverse(J, 1e-3)).all()


def test_dls_matches_svd_filter_formula():
    """J^T (J J^T + lambda I)^-1 = V diag(s / (s^2 + lambda)) U^T (4.13) = (4.14)."""
    for shape in ((3, 7), (6, 7), (7, 4)):
        J = RNG.normal(size=shape)
        lam = 0.05
        U, s, Vt = np.linalg.svd(J, full_matrices=False)
        ref = Vt.T @ np.diag(s / (s ** 2 + lam)) @ U.T
        np.testing.assert_allclose(dls_inverse(J, lam), ref, atol=1e-12)
    np.testing.assert_allclose(dls_inverse(J, 0.0), np.linalg.pinv(J), atol=1e-10)


def test_adaptive_damping_rises_only_near_singularity():
    p = DLSParams(epsilon=0.05, lambda_max=0.01)
    assert adaptive_damping(0.2, p) == 0.0
    assert adaptive_damping(0.05, p) == 0.0
    assert adaptive_damping(0.0, p) == pytest.approx(0.01)
    values = [adaptive_damping(s, p) for s in np.linspace(0.0, 0.05, 11)]
    assert all(a > b for a, b in zip(values, values[1:]))
    # away from the singularity dls_solve is the exact pseudo-inverse solution
    J = planar_jacobian([0.3, 1.2])
    xd = np.array([0.1, -0.2])
    qd, lam = dls_solve(J, xd, p)
    assert lam == 0.0
    np.testing.assert_allclose(qd, np.linalg.solve(J, xd), atol=1e-12)


def test_dls_bounds_joint_speed_at_singularity():
    """(4.12) blows up near the stretched arm; DLS (4.15) keeps qdot bounded."""
    xd = np.array([1.0, 0.0])  # along the stretched arm: unreachable direction
    for q2 in (1e-2, 1e-4, 1e-6, 0.0):
        J = planar_jacobian([0.0, q2])
        qd, lam = dls_solve(J, xd)
        assert lam > 0
        assert np.linalg.norm(qd) < 50.0
    J = planar_jacobian([0.0, 1e-6])
    assert np.linalg.norm(np.linalg.solve(J, xd)) > 1e5


def test_manipulability_and_condition_number():
    # 2-DoF: w = |det J| = l1 l2 |sin q2|, maximal at q2 = +-pi/2
    for q2 in (0.3, 1.0, np.pi / 2, 2.5):
        J = planar_jacobian([0.2, q2])
        assert manipulability(J) == pytest.approx(0.5 * 0.4 * abs(np.sin(q2)), rel=1e-12)
        assert condition_number(J) == pytest.approx(np.linalg.cond(J), rel=1e-12)
    assert manipulability(planar_jacobian([0.2, 0.0])) == pytest.approx(0.0, abs=1e-15)
    J = RNG.normal(size=(6, 7))
    assert manipulability(J) == pytest.approx(np.sqrt(np.linalg.det(J @ J.T)), rel=1e-10)
    assert condition_number(np.array([[1.0, 0.0], [0.0, 0.0]])) == np.inf


def test_null_space_motion_changes_no_endpoint_velocity(chain):
    """(5.1): the secondary task leaves J qdot unchanged (<= 1e-9)."""
    rng = np.random.default_rng(3)
    for q in chain.random_configuration(rng, 50):
        J = chain.jacobian(q)
        xd = rng.normal(size=6)
        N = null_space_projector(J)
        np.testing.assert_allclose(J @ N, 0, atol=1e-9)
        np.testing.assert_allclose(N @ N, N, atol=1e-9)
        for qdot_n in (rng.normal(size=7),
                       joint_limit_avoidance_velocity(q, chain.lower, chain.upper, 5.0),
                       manipulability_gradient(chain.jacobian, q)):
            with_n = task_priority_velocity(J, xd, qdot_n)
            without = task_priority_velocity(J, xd, np.zeros(7))
            assert np.abs(J @ with_n - J @ without).max() <= 1e-9
            np.testing.assert_allclose(J @ with_n, xd, atol=1e-9)


def test_joint_limit_gradient_reduces_the_cost(chain):
    rng = np.random.default_rng(4)
    q = chain.random_configuration(rng)
    qd = joint_limit_avoidance_velocity(q, chain.lower, chain.upper)
    h = 1e-3
    assert (joint_limit_cost(q + h * qd, chain.lower, chain.upper)
            < joint_limit_cost(q, chain.lower, chain.upper))
    assert joint_limit_cost((chain.lower + chain.upper) / 2, chain.lower, chain.upper) == 0
    with pytest.raises(DimensionError):
        joint_limit_cost(q[:3], chain.lower, chain.upper)


def test_manipulability_gradient_matches_finite_difference_and_improves_w(chain):
    q = np.array([0.1, 0.3, -0.2, 0.15, 0.4, -0.3, 0.2])  # near the straight singular arm
    w = lambda qq: manipulability(chain.jacobian(qq))  # noqa: E731
    g = manipulability_gradient(chain.jacobian, q)
    assert w(q + 1e-3 * g / np.linalg.norm(g)) > w(q)
    e = np.zeros(7)
    e[3] = 1e-5
    assert g[3] == pytest.approx((w(q + e) - w(q - e)) / 2e-5, rel=1e-4)


def test_thin_svd_is_numpys_svd():
    for shape in ((6, 7), (7, 6), (3, 3)):
        J = RNG.normal(size=shape)
        U, s, Vt = thin_svd(J)
        Un, sn, Vtn = np.linalg.svd(J, full_matrices=False)
        assert U.shape == Un.shape and Vt.shape == Vtn.shape
        np.testing.assert_allclose(s, sn, atol=1e-12)
        np.testing.assert_allclose((U * s) @ Vt, J, atol=1e-12)
        np.testing.assert_allclose(U.T @ U, np.eye(len(s)), atol=1e-12)
        np.testing.assert_allclose(Vt @ Vt.T, np.eye(len(s)), atol=1e-12)
        np.testing.assert_allclose(thin_svd(J, compute_uv=False), sn, atol=1e-12)


def test_closed_form_manipulability_gradient_matches_central_differences(chain):
    """The bracket form of dJ/dq against central differences of w(q) of the numpy DH chain,
    away from and near a singularity."""
    for q in (np.array([0.3, 0.7, -0.4, -1.2, 0.5, 0.9, -0.3]),
              np.array([0.1, 0.3, -0.2, 0.15, 0.4, -0.3, 0.2])):
        J = chain.jacobian(q)
        g = manipulability_gradient_serial(J)
        np.testing.assert_allclose(g, manipulability_gradient(chain.jacobian, q), atol=1e-8)
        np.testing.assert_allclose(manipulability_gradient_serial(J, thin_svd(J)), g)


def test_closed_form_manipulability_gradient_with_a_prismatic_joint():
    """A pinocchio chain of revolute, prismatic and revolute joints, a tool point off the
    last axis: the closed form against central differences of pinocchio's Jacobians."""
    import pinocchio as pin
    model = pin.Model()
    parent = 0
    for k, joint in enumerate([pin.JointModelRZ(), pin.JointModelRY(), pin.JointModelPX(),
                               pin.JointModelRX(), pin.JointModelRY(), pin.JointModelPZ(),
                               pin.JointModelRZ()]):
        placement = pin.SE3(pin.utils.rotate('x', 0.3 * k), np.array([0.1, 0.05 * k, 0.2]))
        parent = model.addJoint(parent, joint, placement, f'j{k}')
        model.appendBodyToJoint(parent, pin.Inertia.Random(), pin.SE3.Identity())
    fid = model.addFrame(pin.Frame('tool', parent, 0, pin.SE3(np.eye(3), np.array(
        [0.05, -0.02, 0.1])), pin.FrameType.OP_FRAME))
    data = model.createData()

    def jacobian(q):
        return pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)

    q = np.array([0.2, -0.4, 0.3, 0.7, -0.5, 0.25, 0.1])
    np.testing.assert_allclose(manipulability_gradient_serial(jacobian(q)),
                               manipulability_gradient(jacobian, q), atol=1e-8)


def test_elbow_as_secondary_endpoint_on_planar_arm():
    """Notes' example: qdot_N = [J_E^+ xdot_E; 0], projected; endpoint unaffected."""
    q = np.array([0.4, 1.0])
    # a 3-link planar arm from a 2-link one plus a wrist: endpoint task is (x, y) only
    l = np.array([0.5, 0.4, 0.3])

    def jac_end(qq):
        c = np.cumsum(qq)
        return np.array([[-np.sum(l[i:] * np.sin(c[i:])) for i in range(3)],
                         [np.sum(l[i:] * np.cos(c[i:])) for i in range(3)]])

    q3 = np.r_[q, -0.6]
    J = jac_end(q3)
    J_elbow = np.zeros((2, 3))
    J_elbow[:, :2] = planar_jacobian(q3[:2])  # the 2-link arm's tip is the elbow (joint 3)
    xd_e = np.array([0.0, 0.1])
    qn = elbow_null_velocity(J_elbow, xd_e, n_elbow_joints=2)
    np.testing.assert_allclose(J_elbow @ qn, xd_e, atol=1e-12)
    assert qn[2] == 0.0
    xd = np.array([0.05, 0.0])
    qdot = task_priority_velocity(J, xd, qn)
    np.testing.assert_allclose(J @ qdot, xd, atol=1e-12)
    assert planar_elbow(q3[:2]).shape == (2,)


def test_three_priority_levels(chain):
    """Level 1 exact; level 2 exact where possible; level 3 never disturbs 1 or 2."""
    rng = np.random.default_rng(5)
    q = chain.random_configuration(rng)
    J = chain.jacobian(q)
    J1, x1 = J[:3], rng.normal(size=3)       # endpoint position
    J2, x2 = J[3:5], rng.normal(size=2)      # two orientation rows
    J3, x3 = np.eye(7), joint_limit_avoidance_velocity(q, chain.lower, chain.upper, 10.0)
    q12 = prioritized_velocity([(J1, x1), (J2, x2)])
    q123 = prioritized_velocity([(J1, x1), (J2, x2), (J3, x3)])
    for qd in (q12, q123):
        np.testing.assert_allclose(J1 @ qd, x1, atol=1e-9)
        np.testing.assert_allclose(J2 @ qd, x2, atol=1e-9)
    assert np.linalg.norm(q123 - q12) > 1e-6  # the third level did something
    # with damping, lower levels still leave the higher levels' task velocity untouched
    q1d = prioritized_velocity([(J1, x1)], damping=1e-2)
    q12d = prioritized_velocity([(J1, x1), (J2, x2)], damping=1e-2)
    q123d = prioritized_velocity([(J1, x1), (J2, x2), (J3, x3)], damping=1e-2)
    np.testing.assert_allclose(J1 @ q123d, J1 @ q1d, atol=1e-9)
    np.testing.assert_allclose(J2 @ q123d, J2 @ q12d, atol=1e-9)
    assert np.linalg.norm(J1 @ q1d - x1) > 1e-9  # damping did act on level 1
    with pytest.raises(InputError):
        prioritized_velocity([])


def test_iiwa_elbow_as_secondary_endpoint_through_its_own_jacobian():
    """Endpoint position first, the elbow (link_4 origin) second: endpoint unchanged."""
    from robolab_ros.manipulator.model import RobotModel
    from robolab_ros.robots import IIWA_TIP_FRAME, iiwa_urdf_path
    model = RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME)
    rng = np.random.default_rng(8)
    for q in model.random_configuration(rng, 10):
        J = model.jacobian(q)[:3]
        J_e = model.frame_jacobian(q, 'lbr_iiwa_link_4')[:3]
        assert np.all(J_e[:, 3:] == 0)  # the elbow moves with joints 1-3 only
        xd, xd_e = rng.normal(size=(2, 3))
        q_notes = task_priority_velocity(J, xd, elbow_null_velocity(J_e, xd_e, 3))
        q_levels = prioritized_velocity([(J, xd), (J_e, xd_e)])
        q_plain = task_priority_velocity(J, xd, np.zeros(7))
        for qd in (q_notes, q_levels):
            assert np.abs(J @ qd - J @ q_plain).max() <= 1e-9
        # the second level gets the elbow velocity as close as the null space allows
        err_levels = np.linalg.norm(J_e @ q_levels - xd_e)
        assert err_levels <= np.linalg.norm(J_e @ q_plain - xd_e) + 1e-12
        assert err_levels <= np.linalg.norm(J_e @ q_notes - xd_e) + 1e-9

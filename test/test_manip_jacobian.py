"""Velocity-propagation Jacobian (7.8)-(7.12): finite differences and pinocchio."""

import numpy as np
import pytest

from robolab_ros.manipulator.dh import DHChain, DHLink, iiwa_dh_chain
from robolab_ros.rotations import make_transform, rot_x, rotation_vector


def _fd_jacobian(fk, q, h=1e-6):
    """Central differences: linear rows from positions, angular rows from log(R+ R-^T)/2h."""
    J = np.zeros((6, len(q)))
    for i in range(len(q)):
        dq = np.zeros(len(q))
        dq[i] = h
        Tp, Tm = fk(q + dq), fk(q - dq)
        J[:3, i] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        J[3:, i] = rotation_vector(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * h)
    return J


def test_iiwa_jacobian_matches_pinocchio_local_world_aligned(iiwa):
    rng = np.random.default_rng(11)
    for convention in ('standard', 'modified'):
        chain = iiwa_dh_chain(convention)
        worst = 0.0
        for q in iiwa.random_configuration(rng, 300):
            worst = max(worst, np.abs(chain.jacobian(q) - iiwa.jacobian(q)).max())
        assert worst <= 1e-9, (convention, worst)


def test_iiwa_jacobian_matches_finite_differences():
    chain = iiwa_dh_chain()
    rng = np.random.default_rng(12)
    for q in chain.random_configuration(rng, 30):
        np.testing.assert_allclose(chain.jacobian(q), _fd_jacobian(chain.fk, q), atol=1e-8)


@pytest.mark.parametrize('convention', ['standard', 'modified'])
def test_prismatic_and_revolute_columns_match_finite_differences(convention):
    links = [DHLink(a=0.1, alpha=np.pi / 2, d=0.3, theta=0.2),
             DHLink(a=0.05, alpha=-np.pi / 2, d=0.1, theta=np.pi / 2, joint='prismatic'),
             DHLink(a=0.25, alpha=0.3, d=-0.05, theta=-0.4),
             DHLink(a=0.0, alpha=-np.pi / 2, d=0.2, joint='prismatic'),
             DHLink(a=0.1, alpha=0.0, d=0.08)]
    chain = DHChain(links, convention, T_base=make_transform(rot_x(0.4), [0.1, 0, 0]),
                    T_tool=make_transform(p=[0.0, 0.05, 0.1]))
    rng = np.random.default_rng(13)
    for q in rng.uniform(-1.5, 1.5, (30, 5)):
        J = chain.jacobian(q)
        np.testing.assert_allclose(J, _fd_jacobian(chain.fk, q), atol=1e-8)
        # prismatic columns have no angular part (7.11)
        np.testing.assert_array_equal(J[3:, [1, 3]], 0.0)


def test_angular_column_is_joint_axis_not_scaled_by_q():
    """Erratum (7.12): J_w,i = z_{i-1}, independent of the joint value q_i."""
    chain = iiwa_dh_chain()
    q = np.array([0.3, -0.7, 1.1, 0.9, -0.2, 0.5, 2.0])
    F = chain.frames(q)
    J = chain.jacobian(q)
    for i in range(7):
        np.testing.assert_allclose(J[3:, i], F[i][:3, 2], atol=1e-15)
        np.testing.assert_allclose(np.linalg.norm(J[3:, i]), 1.0, atol=1e-15)
    # twist of the endpoint: v = J qd equals the finite-difference motion along q + t qd
    qd = np.array([0.2, -0.1, 0.3, 0.05, -0.4, 0.25, 1.0])
    h = 1e-6
    Tp, Tm = chain.fk(q + h * qd), chain.fk(q - h * qd)
    twist = np.r_[(Tp[:3, 3] - Tm[:3, 3]) / (2 * h),
                  rotation_vector(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * h)]
    np.testing.assert_allclose(J @ qd, twist, atol=1e-8)

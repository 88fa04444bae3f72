"""Product-of-exponentials kinematics (§7.1) against scipy's expm, the DH chains (7.1)-(7.12),
pinocchio (FK, WORLD / LOCAL / LOCAL_WORLD_ALIGNED Jacobians) and the planar closed form (4.3).
"""

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import expm

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.manipulator.dh import DHChain, DHLink, iiwa_dh_chain
from robolab_ros.manipulator.ik import solve_ik
from robolab_ros.manipulator.planar import planar_fk
from robolab_ros.manipulator.poe import (PoEChain, exp_twist, iiwa_poe_chain, screw_prismatic,
                                         screw_revolute, twist_matrix)

RNG = np.random.default_rng(77)


def random_unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def test_exp_twist_is_the_matrix_exponential():
    for _ in range(30):
        S = screw_revolute(random_unit(RNG), RNG.normal(size=3))
        theta = RNG.uniform(-4, 4)
        np.testing.assert_allclose(exp_twist(S, theta), expm(twist_matrix(S) * theta),
                                   atol=1e-12)
        S = screw_prismatic(random_unit(RNG))
        np.testing.assert_allclose(exp_twist(S, theta), expm(twist_matrix(S) * theta),
                                   atol=1e-12)


def test_iiwa_poe_is_the_urdf_through_pinocchio(iiwa):
    # independent reference: pinocchio's FK of lbr_iiwa_link_7 and its frame Jacobians
    chain = iiwa_poe_chain()
    fid = iiwa.model.getFrameId('lbr_iiwa_link_7')
    for q in iiwa.random_configuration(RNG, 25):
        np.testing.assert_allclose(chain.fk(q), iiwa.fk(q), atol=1e-10)
        np.testing.assert_allclose(chain.fk_body(q), iiwa.fk(q), atol=1e-10)
        np.testing.assert_allclose(chain.jacobian(q), iiwa.jacobian(q), atol=1e-10)
        pin.computeJointJacobians(iiwa.model, iiwa.data, q)
        pin.updateFramePlacements(iiwa.model, iiwa.data)
        for frame, mine in ((pin.WORLD, chain.space_jacobian(q)),
                            (pin.LOCAL, chain.body_jacobian(q))):
            ref = pin.getFrameJacobian(iiwa.model, iiwa.data, fid, frame)
            np.testing.assert_allclose(mine, ref, atol=1e-10)
    # the screws pinocchio gives at q = 0 are the hand-read URDF table
    from_model = PoEChain.from_robot_model(iiwa)
    np.testing.assert_allclose(from_model.screws, chain.screws, atol=1e-10)
    np.testing.assert_allclose(from_model.M, chain.M, atol=1e-10)


def test_iiwa_poe_and_dh_agree():
    # the DH chain reaches the same point; its endpoint frame is link_7's turned by a constant
    dh, poe = iiwa_dh_chain(), iiwa_poe_chain()
    offset = np.linalg.inv(dh.fk(np.zeros(7))) @ poe.fk(np.zeros(7))
    for q in RNG.uniform(-2.5, 2.5, (50, 7)):
        T_dh, T_poe = dh.fk(q), poe.fk(q)
        np.testing.assert_allclose(T_poe[:3, 3], T_dh[:3, 3], atol=1e-12)
        np.testing.assert_allclose(np.linalg.inv(T_dh) @ T_poe, offset, atol=1e-12)
        np.testing.assert_allclose(poe.jacobian(q), dh.jacobian(q), atol=1e-12)
    # and the chain built from the DH table is the DH chain, frame for frame
    from_dh = PoEChain.from_dh(dh)
    for q in RNG.uniform(-2.5, 2.5, (20, 7)):
        np.testing.assert_allclose(from_dh.fk(q), dh.fk(q), atol=1e-12)


@pytest.mark.parametrize('convention', ['standard', 'modified'])
def test_mixed_revolute_prismatic_dh_chain(convention):
    links = [DHLink(a=0.3, alpha=0.5, d=0.2, theta=0.1),
             DHLink(a=0.1, alpha=-1.2, d=0.4, theta=0.3, joint='prismatic'),
             DHLink(a=0.25, alpha=0.9, d=-0.1, theta=-0.7),
             DHLink(a=0.0, alpha=1.4, d=0.15, theta=0.2, joint='prismatic'),
             DHLink(a=0.2, alpha=0.0, d=0.05)]
    T_base = expm(twist_matrix(screw_revolute(random_unit(RNG), [0.1, 0.2, 0.3])) * 0.8)
    dh = DHChain(links, convention, T_base=T_base)
    poe = PoEChain.from_dh(dh)
    for q in RNG.uniform(-1.5, 1.5, (30, 5)):
        np.testing.assert_allclose(poe.fk(q), dh.fk(q), atol=1e-12)
        np.testing.assert_allclose(poe.jacobian(q), dh.jacobian(q), atol=1e-12)
        np.testing.assert_allclose(poe.fk_body(q), dh.fk(q), atol=1e-12)


def test_planar_arm_from_the_urdf_is_the_closed_form(arm2):
    chain = PoEChain.from_robot_model(arm2)
    for q in RNG.uniform(-np.pi, np.pi, (30, 2)):
        x, y, phi = planar_fk(q, orientation=True)
        T = chain.fk(q)
        np.testing.assert_allclose(T[[0, 2], 3], [x, y], atol=1e-12)      # notes' (x, y)
        assert np.arctan2(T[2, 0], T[0, 0]) == pytest.approx(phi, abs=1e-12)


def test_ik_solves_on_the_poe_chain():
    chain = iiwa_poe_chain()
    q_goal = np.array([0.3, 0.7, -0.4, -1.2, 0.5, 0.9, -0.2])
    res = solve_ik(chain, chain.fk(q_goal), q_goal + 0.2, seeds=0)
    assert res.success
    np.testing.assert_allclose(chain.fk(res.q), chain.fk(q_goal), atol=1e-6)


def test_bad_input():
    with pytest.raises(InputError, match=r'screws\[1\] .* is not a screw axis'):
        PoEChain(np.eye(4), [screw_revolute([0, 0, 1], [0, 0, 0]), [0, 0, 0, 0, 0, 2.0]])
    with pytest.raises(DimensionError, match=r'screws has shape \(2, 5\)'):
        PoEChain(np.eye(4), np.zeros((2, 5)))
    with pytest.raises(InputError, match='M must be a homogeneous transform'):
        PoEChain(2 * np.eye(4), [screw_prismatic([1, 0, 0])])
    chain = iiwa_poe_chain()
    with pytest.raises(DimensionError, match='q has length 6; expected 7'):
        chain.fk(np.zeros(6))
    with pytest.raises(InputError, match='q must be finite'):
        chain.jacobian([np.nan] * 7)

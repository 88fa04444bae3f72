"""DH chains (7.1)-(7.7): both conventions, prismatic joints, the iiwa table against pinocchio."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.manipulator.dh import (DHChain, DHLink, dh_modified, dh_standard,
                                        iiwa_dh_chain, standard_to_modified)
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.robots import IIWA_JOINTS
from robolab_ros.rotations import make_transform, rot_x, rot_z


def _trans(x=0.0, y=0.0, z=0.0):
    return make_transform(p=[x, y, z])


def test_link_transform_is_product_of_four_motions():
    """(7.2) is (7.1) multiplied out; Craig's form is Rx Tx Rz Tz."""
    rng = np.random.default_rng(0)
    for a, alpha, d, theta in rng.uniform(-2, 2, (20, 4)):
        std = (make_transform(rot_z(theta)) @ _trans(z=d) @ _trans(x=a)
               @ make_transform(rot_x(alpha)))
        np.testing.assert_allclose(dh_standard(a, alpha, d, theta), std, atol=1e-14)
        mod = (make_transform(rot_x(alpha)) @ _trans(x=a) @ make_transform(rot_z(theta))
               @ _trans(z=d))
        np.testing.assert_allclose(dh_modified(a, alpha, d, theta), mod, atol=1e-14)


def test_planar_two_link_dh_is_notes_4_3():
    l1, l2 = 0.7, 0.3
    chain = DHChain([DHLink(a=l1), DHLink(a=l2)])
    for q in np.random.default_rng(1).uniform(-3, 3, (20, 2)):
        p = chain.fk(q)[:3, 3]
        np.testing.assert_allclose(p, [l1 * np.cos(q[0]) + l2 * np.cos(q.sum()),
                                       l1 * np.sin(q[0]) + l2 * np.sin(q.sum()), 0],
                                   atol=1e-14)


def test_cartesian_prismatic_chain_with_offsets():
    """PPP gantry: x, y, z slides with offsets; FK is the offset plus q."""
    links = [DHLink(alpha=-np.pi / 2, theta=-np.pi / 2, d=0.1, joint='prismatic'),
             DHLink(alpha=-np.pi / 2, theta=-np.pi / 2, d=0.2, joint='prismatic'),
             DHLink(d=0.3, joint='prismatic')]
    chain = DHChain(links)
    q = np.array([0.5, -0.25, 0.125])
    F = chain.frames(q)
    assert F.shape == (4, 4, 4)
    # joint 1 slides along z0 = world z by d1 + q1
    np.testing.assert_allclose(F[1][:3, 3], [0, 0, 0.6], atol=1e-14)
    # the three slide directions z0, z1, z2 are mutually orthogonal
    Z = np.array([F[i][:3, 2] for i in range(3)])
    np.testing.assert_allclose(Z @ Z.T, np.eye(3), atol=1e-14)
    # moving q_i by h moves the endpoint by h along z_{i-1}
    for i in range(3):
        dq = np.zeros(3)
        dq[i] = 0.01
        np.testing.assert_allclose(chain.fk(q + dq)[:3, 3] - chain.fk(q)[:3, 3], 0.01 * Z[i],
                                   atol=1e-14)


def _iiwa_check(chain, iiwa, n=1000):
    rng = np.random.default_rng(7)
    Q = iiwa.random_configuration(rng, n)
    # one constant frame offset between the DH endpoint frame and link_7
    R_off = chain.fk(Q[0])[:3, :3].T @ iiwa.fk(Q[0])[:3, :3]
    dp = dr = 0.0
    for q in Q:
        Td, Tp = chain.fk(q), iiwa.fk(q)
        dp = max(dp, np.abs(Td[:3, 3] - Tp[:3, 3]).max())
        dr = max(dr, np.abs(Td[:3, :3] @ R_off - Tp[:3, :3]).max())
    assert dp <= 1e-9, dp
    assert dr <= 1e-9, dr


def test_iiwa_standard_dh_matches_pinocchio_on_1000_configs(iiwa):
    chain = iiwa_dh_chain('standard')
    assert chain.joint_names == IIWA_JOINTS
    np.testing.assert_allclose(chain.lower, iiwa.lower, atol=1e-12)
    np.testing.assert_allclose(chain.upper, iiwa.upper, atol=1e-12)
    _iiwa_check(chain, iiwa)


def test_iiwa_modified_dh_matches_pinocchio_on_1000_configs(iiwa):
    _iiwa_check(iiwa_dh_chain('modified'), iiwa)


def test_iiwa_every_dh_frame_sits_on_its_joint_axis(iiwa):
    """Frame i-1's z axis is joint i's axis (standard), frame i's (modified): FK to every frame."""
    import pinocchio as pin
    rng = np.random.default_rng(3)
    for convention in ('standard', 'modified'):
        chain = iiwa_dh_chain(convention)
        for q in iiwa.random_configuration(rng, 20):
            F = chain.frames(q)
            axis_frames = F[:-1] if convention == 'standard' else F[1:]
            pin.forwardKinematics(iiwa.model, iiwa.data, q)
            for i in range(7):
                oMi = iiwa.data.oMi[i + 1]
                axis = oMi.rotation[:, 2]  # URDF axis 'z' of every iiwa joint
                np.testing.assert_allclose(axis_frames[i][:3, 2], axis, atol=1e-9)
                offset = axis_frames[i][:3, 3] - oMi.translation
                np.testing.assert_allclose(np.cross(offset, axis), 0, atol=1e-9)


def _urdf_from_dh(chain):
    """An independent URDF of a standard-DH chain: joint i moves about z of frame i-1."""
    def origin(T):
        rpy = Rotation.from_matrix(T[:3, :3]).as_euler('xyz')
        return (f'<origin xyz="{float(T[0, 3])!r} {float(T[1, 3])!r} {float(T[2, 3])!r}" '
                f'rpy="{float(rpy[0])!r} {float(rpy[1])!r} {float(rpy[2])!r}"/>')
    parts = ['<robot name="dh"><link name="l0"/>']
    fixed_prev = chain.T_base
    for i, lk in enumerate(chain.links, start=1):
        kind = 'prismatic' if lk.joint == 'prismatic' else 'revolute'
        parts.append(f'<joint name="j{i}" type="{kind}"><parent link="l{i - 1}"/>'
                     f'<child link="l{i}"/>{origin(fixed_prev)}<axis xyz="0 0 1"/>'
                     f'<limit lower="-10" upper="10" effort="1" velocity="1"/></joint>'
                     f'<link name="l{i}"/>')
        fixed_prev = dh_standard(lk.a, lk.alpha, lk.d, lk.theta)
    parts.append(f'<joint name="jtip" type="fixed"><parent link="l{len(chain.links)}"/>'
                 f'<child link="tip"/>{origin(fixed_prev @ chain.T_tool)}</joint>'
                 '<link name="tip"/></robot>')
    return ''.join(parts)


@pytest.fixture(scope='module')
def mixed_chain():
    """R P R R P R chain with offsets, a base and a tool transform."""
    links = [DHLink(a=0.1, alpha=np.pi / 2, d=0.3, theta=0.2),
             DHLink(a=0.05, alpha=-np.pi / 2, d=0.1, theta=np.pi / 2, joint='prismatic'),
             DHLink(a=0.25, alpha=0.3, d=-0.05, theta=-0.4),
             DHLink(a=0.0, alpha=-np.pi / 2, d=0.2, theta=0.0),
             DHLink(a=0.02, alpha=np.pi / 2, d=0.15, theta=0.1, joint='prismatic'),
             DHLink(a=0.0, alpha=0.0, d=0.08, theta=0.0)]
    T_base = make_transform(rot_z(0.3) @ rot_x(0.2), [0.1, -0.2, 0.05])
    T_tool = make_transform(rot_x(-0.5), [0.0, 0.01, 0.04])
    return DHChain(links, T_base=T_base, T_tool=T_tool)


def test_mixed_chain_matches_pinocchio_in_both_conventions(mixed_chain, tmp_path):
    path = tmp_path / 'dh.urdf'
    path.write_text(_urdf_from_dh(mixed_chain))
    ref = RobotModel.from_urdf(str(path), 'tip')
    mod_links, T_tool = standard_to_modified(mixed_chain.links)
    modified = DHChain(mod_links, 'modified', T_base=mixed_chain.T_base,
                       T_tool=T_tool @ mixed_chain.T_tool)
    for q in np.random.default_rng(5).uniform(-1.5, 1.5, (100, 6)):
        T_ref = ref.fk(q)
        np.testing.assert_allclose(mixed_chain.fk(q), T_ref, atol=1e-12)
        np.testing.assert_allclose(modified.fk(q), T_ref, atol=1e-12)


def test_limits_and_bad_input():
    chain = DHChain([DHLink(a=1.0, lower=-1.0, upper=1.0), DHLink(a=1.0)])
    assert chain.within_limits([0.5, 3.0])
    assert not chain.within_limits([1.5, 0.0])
    with pytest.raises(DimensionError, match='q has length 3; expected 2'):
        chain.fk([0, 0, 0])
    with pytest.raises(InputError, match='finite'):
        chain.jacobian([0, np.nan])
    with pytest.raises(InputError, match="'revolute' or 'prismatic'"):
        DHLink(joint='spherical')
    with pytest.raises(InputError, match='lower limit'):
        DHLink(lower=1.0, upper=0.0)
    with pytest.raises(InputError, match='convention'):
        DHChain([DHLink()], convention='craig')
    with pytest.raises(InputError, match='homogeneous'):
        DHChain([DHLink()], T_tool=2 * np.eye(4))
    with pytest.raises(DimensionError, match='T_base'):
        DHChain([DHLink()], T_base=np.eye(3))

"""Manipulator kinematics and dynamics per call, 7-DoF iiwa: our DH code against pinocchio.

Rows: our DH FK (7.7), velocity-propagation Jacobian (7.12) and the adaptive DLS solve
(4.13)-(4.15); the same pipeline through :class:`RobotModel` (pinocchio); M(q), G(q) and the
other dynamics calls through pinocchio (wrapper and raw); IK solves.
"""

import numpy as np
import pinocchio as pin

from bench.common import Table, time_us
from robolab_ros.manipulator.dh import iiwa_dh_chain
from robolab_ros.manipulator.ik import solve_ik
from robolab_ros.manipulator.inverses import dls_solve
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.robots import IIWA_TIP_FRAME, iiwa_urdf_path


def run(repeat=2000):
    chain = iiwa_dh_chain()
    model = RobotModel.from_urdf(iiwa_urdf_path(), IIWA_TIP_FRAME)
    q = np.array([0.3, 0.6, -0.2, -1.1, 0.4, 0.8, 0.1])
    v = np.linspace(-0.5, 0.5, 7)
    xdot = np.array([0.05, -0.02, 0.03, 0.1, 0.0, -0.1])

    def ours():
        chain.fk(q)
        return dls_solve(chain.jacobian(q), xdot)

    def pinocchio_pipeline():
        model.fk(q)
        return dls_solve(model.jacobian(q), xdot)

    J = model.jacobian(q)
    pm, pd, fid = model.model, model.data, model.tip_frame_id
    kin = [
        ('ours: DH FK (7.7)', lambda: chain.fk(q)),
        ('ours: velocity-propagation Jacobian (7.12)', lambda: chain.jacobian(q)),
        ('DLS solve, adaptive damping (4.13)-(4.15)', lambda: dls_solve(J, xdot)),
        ('ours: DH FK + Jacobian + DLS', ours),
        ('pinocchio: RobotModel.fk', lambda: model.fk(q)),
        ('pinocchio: RobotModel.jacobian', lambda: model.jacobian(q)),
        ('pinocchio: fk + jacobian + DLS', pinocchio_pipeline),
        ('pinocchio raw: computeFrameJacobian', lambda: pin.computeFrameJacobian(
            pm, pd, q, fid, pin.LOCAL_WORLD_ALIGNED)),
    ]
    dyn = [
        ('M(q): RobotModel.mass_matrix (CRBA)', lambda: model.mass_matrix(q)),
        ('G(q): RobotModel.gravity', lambda: model.gravity(q)),
        ('C qd + G: RobotModel.nonlinear_effects', lambda: model.nonlinear_effects(q, v)),
        ('RNEA: RobotModel.rnea', lambda: model.rnea(q, v, v)),
        ('ABA: RobotModel.aba', lambda: model.aba(q, v, v)),
        ('pinocchio raw: crba', lambda: pin.crba(pm, pd, q)),
        ('pinocchio raw: computeGeneralizedGravity',
         lambda: pin.computeGeneralizedGravity(pm, pd, q)),
    ]
    T_near = model.fk(q + 0.01)
    T_far = model.fk(np.array([-1.0, -0.8, 1.2, 1.4, -0.9, -1.0, 0.5]))
    ik = [
        ('solve_ik, target 0.01 rad/joint away (tracking)', lambda: solve_ik(model, T_near, q)),
        ('solve_ik, distant target', lambda: solve_ik(model, T_far, q)),
    ]
    tables = []
    for title, rows, rep in (('Manipulator kinematics, 7-DoF iiwa (per call)', kin, repeat),
                             ('Manipulator dynamics through pinocchio, 7-DoF iiwa', dyn, repeat),
                             ('Inverse kinematics, 7-DoF iiwa (full pose, tol 1e-6)', ik,
                              max(repeat // 20, 20))):
        out = []
        for name, fn in rows:
            med, p99 = time_us(fn, rep)
            out.append([name, med, p99])
        tables.append(Table(title, ['call', 'median us', 'p99 us'], out))
    return tables

"""The endpoint wrench from joint torques, F = J^-T tau (4.9): force sensing without a sensor.

A joint torque balances the dynamics of the arm and whatever the arm pushes against. Take
the model's share away and what is left is the torque of the wrench the endpoint exerts on
the environment, tau_ext = J^T F (4.8); inverting the transpose gives F (4.9):

    tau_ext = tau_m - tau_model,      F = (J^T)^+ tau_ext

``tau_model`` is G(q) (quasi-static), C(q, qd) qd + G(q) with ``qd``, or the full inverse
dynamics M(q) qdd + C(q, qd) qd + G(q) (6.5) with ``qd`` and ``qdd``. J^T is n x 6: for a
redundant arm (n > 6) it is tall and the inverse is the left pseudo-inverse (4.11) of J^T,
(J J^T)^-1 J, the wrench whose torques J^T F are nearest to tau_ext; the part of tau_ext
in the null space of J (a null-space torque, a push on an elbow) cannot come from an endpoint
wrench and is returned as the ``residual``. With fewer joints than six (the planar arm) the
torques do not determine the whole wrench: the estimate is the minimum-norm wrench that makes
them, and the wrench of a task of m <= n rows comes from those rows of J
(:func:`wrench_from_joint_torques`). Near a singularity the damped least-squares form
(4.14) of J^T, (J J^T + lambda I)^-1 J with the adaptive lambda of
:func:`~robolab_ros.manipulator.inverses.adaptive_damping`, keeps the estimate bounded: a
wrench along a direction the arm has lost (sigma -> 0) makes no joint torque, so it cannot
be seen, and the estimate reads it as zero instead of dividing the torque noise by sigma.

Sign and frame are those of the endpoint laws' F_m (:func:`~robolab_ros.control.
endpoint_control.wrench_on_environment`): the wrench the endpoint exerts **on** the
environment, force N and moment N m about the endpoint (tool offset included), in the base
frame's axes (the rows of the LOCAL_WORLD_ALIGNED Jacobian). At rest against a table below,
the force points down (-z). The measured torque must be what the motors apply: a
position-controlled motor's servo torque, or a joint torque sensor; a torque-controlled
motor's command is not a measurement of the contact (see the endpoint controller's
``wrench_source``).
"""

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from robolab_ros.errors import DimensionError, InputError
from robolab_ros.manipulator.inverses import DLSParams, adaptive_damping, thin_svd


@dataclass(frozen=True, slots=True)
class WrenchEstimate:
    """What :func:`endpoint_wrench_from_torques` found.

    Attributes
    ----------
    wrench : ndarray (6,)
        F = [f; m]: the wrench the endpoint exerts on the environment, base-frame axes,
        moment about the endpoint, N and N m.
    residual : ndarray (n,)
        tau_ext - J^T F, N m: the external joint torque no endpoint wrench explains (null
        space of a redundant arm, contacts elsewhere on the arm, model error, and near a
        singularity the part the damping left out).
    sigma_min : float
        Smallest singular value of J: the estimate's sensitivity to torque errors along
        its direction is 1 / sigma_min (N per N m, or N m per N m).
    damping : float
        The lambda of (4.14) used (0 away from singularities), units of J^2.
    """

    wrench: np.ndarray
    residual: np.ndarray
    sigma_min: float
    damping: float


def endpoint_wrench_from_torques(model, q, tau, qd=None, qdd=None, dls=DLSParams(), J=None,
                                 svd=None):
    """F = J^-T (tau_m - tau_model) (4.9), the endpoint wrench that the joint torques hold.

    Parameters
    ----------
    model : robolab_ros.manipulator.model.RobotModel
        The robot; its endpoint frame (tool offset included) is where F acts.
    q : array_like (n,)
        Joint positions, rad.
    tau : array_like (n,)
        Measured joint torques (the motors' applied torques), N m.
    qd : array_like (n,), optional
        Joint velocities, rad/s: the model torque includes C(q, qd) qd.
    qdd : array_like (n,), optional
        Joint accelerations, rad/s^2 (needs ``qd``): the model torque is the full inverse
        dynamics (6.5). Without ``qd`` the model torque is G(q) (quasi-static).
    dls : DLSParams
        Damping schedule of the inverse near singularities (4.14); ``lambda_max = 0`` gives
        the plain pseudo-inverse (4.11) and an InputError at a singularity.
    J : ndarray (6, n), optional
        The endpoint Jacobian at ``q`` (:meth:`RobotModel.jacobian`) if already computed.
    svd : tuple (U, s, Vt), optional
        Its thin SVD (:func:`~robolab_ros.manipulator.inverses.thin_svd`), likewise.

    Returns
    -------
    WrenchEstimate

    Examples
    --------
    The notes' planar 2-DoF arm (l1 = 0.5, l2 = 0.4 m, in the x-z plane, gravity -z)
    stretched out along x and pressing up with 2 N on a stop above its tip: the joint
    torques are G(q) + J^T F (4.8) = [(m1 l1 + m2 (l1 + l2)) g, m2 l2 g] + 2 [0.9, 0.4]
    with m1 = 2, m2 = 1 kg, and F comes back from them alone:

    >>> from robolab_ros.manipulator.model import RobotModel
    >>> from robolab_ros.robots import planar_2dof_urdf_path
    >>> arm = RobotModel.from_urdf(planar_2dof_urdf_path(), 'tip')
    >>> q = np.zeros(2)
    >>> F = np.array([0.0, 0.0, 2.0, 0.0, 0.0, 0.0])
    >>> tau = arm.gravity(q) + arm.jacobian(q).T @ F
    >>> np.round(tau, 6).tolist()
    [20.439, 4.724]
    >>> est = endpoint_wrench_from_torques(arm, q, tau)
    >>> np.round(est.wrench[[0, 2]], 9).tolist()
    [0.0, 2.0]
    """
    n = model.nq
    q = model._vec('q', q)
    tau = _torques(tau, n)
    data = model.data
    if qd is None:
        if qdd is not None:
            raise InputError('qdd needs qd: the full inverse dynamics M qdd + C qd + G takes '
                             'both')
        tau_model = pin.computeGeneralizedGravity(model.model, data, q)
    else:
        qd = model._vec('qd', qd)
        qdd = model._zeros if qdd is None else model._vec('qdd', qdd)
        tau_model = pin.rnea(model.model, data, q, qd, qdd)                     # (6.5)
    tau_ext = tau - tau_model
    if J is None:
        J = model._endpoint_state(q, None)[1]
    return wrench_from_joint_torques(J, tau_ext, dls, svd)


def wrench_from_joint_torques(J, tau_ext, dls=DLSParams(), svd=None):
    """F = (J^T)^+_DLS tau_ext = (J J^T + lambda I)^-1 J tau_ext (4.9), (4.11), (4.14).

    The mapping alone, for a torque that is already external (the model's share removed).
    From the thin SVD J = U S V^T: F = U diag(s / (s^2 + lambda)) V^T tau_ext, with lambda
    from :func:`adaptive_damping` of the smallest singular value.

    Parameters
    ----------
    J : ndarray (m, n)
        Endpoint Jacobian, rows [v; w] in base-frame axes (m = 6), or the rows of a task.
    tau_ext : ndarray (n,)
        External joint torque (J^T F of the wrench sought, plus anything else), N m.
    dls : DLSParams
    svd : tuple (U, s, Vt), optional
        The thin SVD of J if already computed.

    Returns
    -------
    WrenchEstimate

    Examples
    --------
    The notes' pendulum after (4.9), a one-joint lever of length l = 0.5 m with the
    endpoint force along its tangent as the one task row (tau = l F): 1 N m at the joint
    is 2 N at the endpoint.

    >>> float(wrench_from_joint_torques(np.array([[0.5]]), np.array([1.0])).wrench[0])
    2.0
    """
    U, s, Vt = thin_svd(J) if svd is None else svd
    s_max, s_min = float(s[0]), float(s[-1])
    lam = adaptive_damping(s_min, dls)
    if s_min <= 1e-12 * s_max and lam == 0.0:
        raise InputError(f'J is singular (sigma_min {s_min:.3e}) and lambda_max is 0: the '
                         f'wrench along the lost direction makes no joint torque; give '
                         f'DLSParams a lambda_max > 0')
    y = np.dot(Vt, tau_ext)
    gain = 1.0 / s if lam == 0.0 else s / (s * s + lam)
    F = np.dot(U, gain * y)                                     # (4.9), (4.11), (4.14)
    residual = tau_ext - np.dot(F, J)                           # tau_ext - J^T F
    return WrenchEstimate(F, residual, s_min, lam)


def _torques(tau, n):
    """``tau`` as a finite float (n,) array: the per-tick screen, then the full check."""
    arr = np.asarray(tau, dtype=float)
    if arr.shape == (n,) and math.isfinite(sum(arr.tolist())):
        return arr
    if arr.shape != (n,):
        got = arr.shape[0] if arr.ndim == 1 else f'shape {arr.shape}'
        raise DimensionError(f'tau has length {got}; expected {n} (one measured torque per '
                             f'joint, N m)')
    raise InputError(f'tau must be finite; got {arr.tolist()} N m')

"""Path planning of the manipulator planner (L8): goals in, untimed paths out.

"Path planning concerns the physical path (set of poses) the robot will follow in space with
no consideration for time" (L8). Timing is the trajectory generator's job
(:mod:`robolab_ros.trajectories.generation`).

- A joint goal (:func:`check_joint_goal`) is checked for unknown joint names, NaN and the
  joint limits; it becomes a joint path of one waypoint.
- A pose goal (:func:`plan_cartesian`) is checked for reachability with IK, then the straight
  line from the current endpoint pose to it is checked by IK at every sample along it
  (:func:`robolab_ros.trajectories.cartesian.ik_along_path`: unreachable samples, joint
  limits, joint jumps, "IK is needed at every point along a path [...] the IK solutions should
  be checked", L8). When the line leaves the workspace (on the iiwa: a line across the top of
  the base passes closer to the shoulder than the folded arm reaches), the planner tries
  retreat via points (:func:`retreat_via_candidates`): the path goes round the base axis
  through a point halfway in azimuth, at the mean radius and height (then higher), carrying
  the tool orientation round with it, and each of the two lines is checked the same way.

- A pose goal planned in joint space (``pose_interpolation: joint``,
  :func:`plan_joint_space`): "IK is only needed for determining joint angles at the start and
  end points" (L8): IK at the goal, seeded with the current position so the solution stays
  on the arm's branch; the goal becomes a joint path of one waypoint, which the generator
  times as a synchronised joint profile (every joint starts and finishes together). The
  endpoint then moves on a curve, not a line.
- Via points (:func:`ik_waypoints`): a path of poses becomes joint waypoints by IK at each
  pose, seeded with the solution at the pose before, which the generator passes through
  without stopping (L8 "xyz waypoints, IK, joint space trajectory").

Every rejection is a :class:`PlanRejected` whose message is the one log line the planner
prints: what was wrong, with numbers.
"""

import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np

from robolab_ros import rotations
from robolab_ros.errors import InputError
from robolab_ros.manipulator.ik import solve_ik
from robolab_ros.trajectories.cartesian import CartesianLine, ik_along_path
from robolab_ros.trajectories.execution import RawTrajectory
from robolab_ros.trajectories.profiles import CubicProfile, PiecewisePolynomial


class PlanRejected(InputError):
    """A goal cannot be planned; the message says why (one log line)."""


def check_joint_goal(names, positions, joints, lower, upper):
    """Validate a joint-space goal (``sensor_msgs/JointState`` names and positions).

    Parameters
    ----------
    names : sequence of str
        Joint names of the goal; a subset of ``joints`` is allowed (the other joints keep
        their commanded position).
    positions : sequence of float
        Goal positions (rad), one per name.
    joints : sequence of str
        The robot's joints.
    lower, upper : array (n,)
        Joint limits (rad), in ``joints`` order.

    Returns
    -------
    (tuple of str, ndarray)
        The names and positions, checked.
    """
    joints = tuple(joints)
    names = tuple(names)
    pos = np.asarray(positions, dtype=float).reshape(-1)
    if not names:
        raise PlanRejected('joint goal has no joint names')
    unknown = [x for x in names if x not in joints]
    if unknown:
        raise PlanRejected(f'joint goal names {unknown} are not joints of the robot '
                           f'{list(joints)}')
    if len(set(names)) != len(names):
        raise PlanRejected(f'joint goal names {list(names)} repeat a joint')
    if pos.size != len(names):
        raise PlanRejected(f'joint goal has {len(names)} names and {pos.size} positions; '
                           'expected one position per name')
    bad = np.flatnonzero(~np.isfinite(pos))
    if bad.size:
        j = int(bad[0])
        raise PlanRejected(f'joint goal position of {names[j]} is {pos[j]}; expected a finite '
                           'number of rad')
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    for name, v in zip(names, pos):
        k = joints.index(name)
        if not lo[k] <= v <= hi[k]:
            raise PlanRejected(f'joint goal {name} = {v:.4f} rad is outside its limits '
                               f'[{lo[k]:.4f}, {hi[k]:.4f}] rad')
    return names, pos


def joint_goal_trajectory(names, positions, joints, hold, max_velocity, max_acceleration,
                          lower, upper):
    """A direct joint goal (``/goal_joints`` at the joint controller) as a one-point
    trajectory from ``hold``: the goal checked by :func:`check_joint_goal` (joints not named
    keep ``hold``), the move timed as the synchronised cubic (8.5) that respects
    ``max_velocity`` and ``max_acceleration`` (rad/s, rad/s^2 per joint).

    Returns
    -------
    (RawTrajectory, ndarray, float)
        The trajectory (starting on receipt), the full goal (rad) and the duration (s).
    """
    names, pos = check_joint_goal(names, positions, joints, lower, upper)
    joints = list(joints)
    goal = np.array(hold, dtype=float)
    for name, v in zip(names, pos):
        goal[joints.index(name)] = v
    T = CubicProfile.from_limits(hold, goal, max_velocity, max_acceleration).duration
    raw = RawTrajectory(tuple(joints), 0.0, [(T, goal.tolist(), [0.0] * goal.size, [])])
    return raw, goal, T


def check_pose(position, quaternion_wxyz, quat_tol=rotations.QUAT_UNIT_TOL):
    """Goal pose -> 4x4 transform; the quaternion must be finite and unit within
    ``quat_tol`` (it is then normalised)."""
    p = np.asarray(position, dtype=float).reshape(-1)
    qv = np.asarray(quaternion_wxyz, dtype=float).reshape(-1)
    if p.size != 3 or qv.size != 4:
        raise PlanRejected(f'goal pose needs 3 position and 4 quaternion values; got '
                           f'{p.size} and {qv.size}')
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(qv))):
        raise PlanRejected(f'goal pose is not finite: position {p.tolist()} m, orientation '
                           f'(w, x, y, z) {qv.tolist()}')
    norm = float(np.linalg.norm(qv))
    if abs(norm - 1.0) > quat_tol:
        raise PlanRejected(f'goal orientation (w, x, y, z) {qv.tolist()} has norm {norm:.4g}; '
                           f'expected a unit quaternion (within {quat_tol})')
    return rotations.make_transform(rotations.quat_to_matrix(qv / norm), p)


def _uniform_s():
    """s(t) = t on [0, 1]: samples evenly spaced along the path."""
    return PiecewisePolynomial([[0.0, 1.0]], [[[0.0, 1.0]]], squeeze=True)


@dataclass(frozen=True)
class LineCheck:
    """IK along one straight line, evenly sampled.

    Attributes
    ----------
    success : bool
    q_end : ndarray (n,)
        Joint positions at the end of the line (rad); NaN where the check stopped early.
    message : str
        The first failure, or ''.
    samples : int
    """

    success: bool
    q_end: np.ndarray
    message: str
    samples: int


def check_line(model, T_start, T_end, q_start, *, step=0.01, angle_step=0.05, max_jump=0.2,
               ik_tol=1e-4, max_iter=100):
    """IK at every sample of the straight line from ``T_start`` to ``T_end`` (4x4, base frame).

    Samples are at most ``step`` m and ``angle_step`` rad apart; each IK is seeded with the
    previous solution (from ``q_start``, rad); a change of any joint above ``max_jump`` rad
    between samples counts as leaving the workspace (a branch change), as do unreachable
    samples and joint limits.
    """
    line = CartesianLine(T_start, T_end, profile=_uniform_s())
    k = max(1, int(math.ceil(max(line.length / step, line.angle / angle_step))))
    path = ik_along_path(model, line, q_start, 1.0 / k, max_jump=max_jump, stop_at_first=True,
                         tol=ik_tol, max_iter=max_iter)
    f = path.first_failure()
    return LineCheck(path.success, path.q[-1].copy(), '' if f is None else f.message,
                     len(path.t))


def retreat_via_candidates(T_start, T_goal, lifts=(0.0, 0.15, 0.3)):
    """Via poses that go round the base z axis instead of across it.

    In cylindrical coordinates (rho, phi, z) about the base z axis, a candidate lies at the
    mean radius and height of start and goal, at the azimuth halfway from start to goal (the
    short way first, then the long way), lifted by each of ``lifts`` (m). Its orientation is
    the start orientation turned about z by the candidate's azimuth change (the tool is
    carried round), then, as a second option, the SLERP (8.27) midpoint of the end
    orientations.
    """
    p0, p1 = T_start[:3, 3], T_goal[:3, 3]
    rho = 0.5 * (math.hypot(p0[0], p0[1]) + math.hypot(p1[0], p1[1]))
    phi0, phi1 = math.atan2(p0[1], p0[0]), math.atan2(p1[1], p1[0])
    dphi = math.atan2(math.sin(phi1 - phi0), math.cos(phi1 - phi0))   # (-pi, pi]
    if abs(dphi) < 1e-6:
        turns = (math.pi / 2, -math.pi / 2)   # same azimuth: go out to either side
    else:
        turns = (0.5 * dphi, 0.5 * dphi - math.copysign(math.pi, dphi))
    z = 0.5 * (p0[2] + p1[2])
    q_mid = rotations.slerp(rotations.quat_from_matrix(T_start[:3, :3]),
                            rotations.quat_from_matrix(T_goal[:3, :3]), 0.5)
    R_mid = rotations.quat_to_matrix(q_mid)
    out = []
    for lift in lifts:
        for turn in turns:
            phi = phi0 + turn
            p = np.array([rho * math.cos(phi), rho * math.sin(phi), z + lift])
            for R in (rotations.rot_z(turn) @ T_start[:3, :3], R_mid):
                out.append(rotations.make_transform(R, p))
    return out


@dataclass(frozen=True)
class CartesianPlan:
    """A checked Cartesian path: straight lines from the start pose through ``poses``.

    Attributes
    ----------
    poses : tuple of ndarray (4, 4)
        Via poses (if any) and the goal, base frame; the path starts at the current pose.
    q_goal : ndarray (n,)
        IK solution at the goal reached along the path (rad).
    via : bool
        A retreat via point was needed.
    message : str
        A summary for the log.
    """

    poses: Tuple[np.ndarray, ...]
    q_goal: np.ndarray
    via: bool
    message: str


def plan_cartesian(model, q_start, T_goal, *, step=0.01, angle_step=0.05, max_jump=0.2,
                   ik_tol=1e-4, goal_seeds=8, candidates=None):
    """Plan a straight line to ``T_goal`` from the endpoint pose at ``q_start``, or a path
    through a retreat via point when the line leaves the workspace.

    Parameters
    ----------
    model : RobotModel
    q_start : array (n,)
        Current joint positions (rad).
    T_goal : array (4, 4)
        Goal endpoint pose in the base frame.
    step, angle_step, max_jump, ik_tol
        See :func:`check_line`.
    goal_seeds : int
        Random IK seeds tried for the goal's reachability check.
    candidates : list of (4, 4), optional
        Via poses to try (default :func:`retreat_via_candidates`).

    Returns
    -------
    CartesianPlan

    Raises
    ------
    PlanRejected
        The goal is out of reach, or neither the line nor any via path is feasible.
    """
    q_start = np.asarray(q_start, dtype=float)
    T_goal = np.asarray(T_goal, dtype=float)
    T_start = model.fk(q_start)
    p_goal = np.round(T_goal[:3, 3], 4).tolist()
    goal_ik = solve_ik(model, T_goal, q_start, seeds=goal_seeds, tol=ik_tol)
    if not goal_ik.success:
        raise PlanRejected(f'goal pose at {p_goal} m is unreachable: IK position error '
                           f'{goal_ik.position_error:.3g} m, orientation error '
                           f'{goal_ik.orientation_error:.3g} rad from the best of '
                           f'{goal_ik.attempts} seeds')
    kw = dict(step=step, angle_step=angle_step, max_jump=max_jump, ik_tol=ik_tol)
    direct = check_line(model, T_start, T_goal, q_start, **kw)
    if direct.success:
        return CartesianPlan((T_goal.copy(),), direct.q_end, False,
                             f'straight line to {p_goal} m ({direct.samples} samples checked)')
    for T_via in (candidates if candidates is not None else
                  retreat_via_candidates(T_start, T_goal)):
        first = check_line(model, T_start, T_via, q_start, **kw)
        if not first.success:
            continue
        second = check_line(model, T_via, T_goal, first.q_end, **kw)
        if second.success:
            p_via = np.round(T_via[:3, 3], 4).tolist()
            return CartesianPlan((T_via.copy(), T_goal.copy()), second.q_end, True,
                                 f'the straight line leaves the workspace ({direct.message}); '
                                 f'going through the retreat via point {p_via} m')
    raise PlanRejected(f'no path to {p_goal} m: the straight line leaves the workspace '
                       f'({direct.message}) and no retreat via point works')


def joint_path_waypoints(names, positions, joints, hold):
    """Full joint waypoints (k, n) from a (possibly partial) joint path: joints missing from
    ``names`` keep ``hold`` (rad)."""
    joints = tuple(joints)
    pos = np.atleast_2d(np.asarray(positions, dtype=float))
    out = np.tile(np.asarray(hold, dtype=float), (pos.shape[0], 1))
    for c, name in enumerate(names):
        out[:, joints.index(name)] = pos[:, c]
    return out



POSE_INTERPOLATIONS = ('cartesian', 'joint')   # how a pose goal is planned
GOAL_IK_TOL = 1e-6   # m and rad: IK at a goal or via pose is the goal itself, not a check


def ik_waypoints(model, q_start, poses, *, tol=GOAL_IK_TOL, seeds=8, max_iter=200):
    """Joint waypoints for endpoint ``poses`` by IK at each (L8: "IK is only needed for
    determining joint angles at the start and end points"), the damped least squares
    (4.13)/(4.14) of :func:`robolab_ros.manipulator.ik.solve_ik`.

    Each pose is seeded with the solution at the pose before (the first with ``q_start``),
    so consecutive waypoints stay on one IK branch; ``seeds`` random seeds are tried only
    when that seed does not converge. The solutions are inside the joint limits (the IK
    keeps them there).

    Parameters
    ----------
    model : RobotModel
    q_start : array (n,)
        Current joint positions (rad).
    poses : sequence of array (4, 4)
        Endpoint poses in the base frame.
    tol : float
        IK tolerance on the position (m) and the orientation (rad) error.
    seeds : int
        Random IK seeds after the chained one.
    max_iter : int
        Iterations per seed.

    Returns
    -------
    ndarray (k, n)
        One joint waypoint per pose (rad).

    Raises
    ------
    PlanRejected
        A pose is unreachable; the message names it, its position and the IK residual.
    """
    prev = np.asarray(q_start, dtype=float)
    out = []
    for i, T in enumerate(poses):
        T = np.asarray(T, dtype=float)
        res = solve_ik(model, T, prev, seeds=seeds, tol=tol, max_iter=max_iter)
        if not res.success:
            raise PlanRejected(f'pose {i} at {np.round(T[:3, 3], 4).tolist()} m is unreachable: '
                               f'IK position error {res.position_error:.3g} m, orientation '
                               f'error {res.orientation_error:.3g} rad from the best of '
                               f'{res.attempts} seeds')
        prev = np.asarray(res.q, dtype=float)
        out.append(prev)
    return np.array(out)


def plan_joint_space(model, q_start, T_goal, *, tol=GOAL_IK_TOL, seeds=8):
    """A pose goal planned in joint space: the IK solution at ``T_goal`` (4x4, base frame)
    nearest the branch of ``q_start`` (rad), see :func:`ik_waypoints`. Its synchronised
    joint profile is the trajectory generator's (every joint starts and finishes together).

    Returns
    -------
    (ndarray (n,), str)
        The goal joint positions (rad) and a summary for the log.

    Raises
    ------
    PlanRejected
        The goal is unreachable.
    """
    q_goal = ik_waypoints(model, q_start, [T_goal], tol=tol, seeds=seeds)[0]
    move = float(np.abs(q_goal - np.asarray(q_start, dtype=float)).max())
    p_goal = np.round(np.asarray(T_goal, dtype=float)[:3, 3], 4).tolist()
    return q_goal, f'joint-space move to {p_goal} m (IK at the goal; largest joint move ' \
                   f'{move:.3f} rad)'

"""joint_controller: executes joint trajectories like joint_trajectory_controller (L3.3, L8).

Subscribes ``/joint_states`` (names reordered to ``joints``) and
``/joint_trajectory_controller/joint_trajectory`` (trajectory_msgs/JointTrajectory: the
topic a real robot's joint_trajectory_controller listens on), and on every joint state
publishes one command on the forward-command topic of its ``command_interface``.

- Trajectory execution (validation, interpolation, start time, path and goal tolerances,
  ``goal_time``): :mod:`robolab_ros.trajectories.execution`; it holds the first measured
  position until a trajectory arrives.
- The feedback law of the interface (PID (2.28) with derivative filter ``tau_f`` and
  ``anti_windup``, the command limited to the URDF's position or velocity limits, on the
  position or velocity interface through a reference model; PD + gravity compensation
  (3.6), its inertia-weighted form, or computed torque on the effort interface):
  :mod:`robolab_ros.control.joint_control`.
- Bad input (found by tools/fuzz.py): a trajectory longer, or starting later, than
  ``max_trajectory_duration`` is refused; a first point less than a tick after the start is
  taken at the start; a state older than the last is ignored unless such states keep coming
  (a clock reset, a state stamped ahead): then the clock is re-anchored on them
  (:meth:`~robolab_ros.ros.diagnostics.InputGaps.went_back`) and the trajectory given up.
  Its lines, accepted trajectories too, are one a second per kind.

With ``accept_goal_joints`` the node also takes ``/goal_joints`` (sensor_msgs/JointState,
a subset of the joints allowed) and moves there by a one-point trajectory timed by the
shortest cubic within ``max_velocity`` / ``max_acceleration``; in the full graph
``/goal_joints`` goes to the manipulator planner instead, so this is off by default.

At start it logs the step response its gains give in the ideal case (overshoot, 2 %
settling time) against ``step_overshoot_max`` / ``step_settling_time_max``, the spec the
graph tests check the measured joint step response against.
"""

import dataclasses
import sys
import time

import numpy as np
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from trajectory_msgs.msg import JointTrajectory

from robolab_ros.control.joint_control import (EFFORT_LAWS, INTERFACES, JointControlParams,
                                               JointTrackingController,
                                               predicted_step_metrics)
from robolab_ros.control.pid import ANTI_WINDUP
from robolab_ros.errors import InputError
from robolab_ros.manipulator.model import RobotModel
from robolab_ros.ros.params import (Param, ParameterError, declare_all, finite_list,
                                      non_negative, one_of, positive, priority)
from robolab_ros.ros.cdr import Float64ArrayWriter
from robolab_ros.ros.conversions import seconds
from robolab_ros.ros.joint_states import JointStateReader
from robolab_ros.ros.log_throttle import KindThrottle
from robolab_ros.ros.runtime import run_node
from robolab_ros.ros.diagnostics import OK, WARN, InputGaps, NodeDiagnostics
from robolab_ros.ros.topics import COMMAND_TOPICS, GOAL_JOINTS, JOINT_STATES, JOINT_TRAJECTORY
from robolab_ros.robots import IIWA_JOINTS, IIWA_TIP_FRAME, resolve_urdf
from robolab_ros.trajectories.execution import (RawTrajectory, Tolerances, TrajectoryExecutor,
                                                TrajectoryRejected, validate_trajectory)
from robolab_ros.trajectories.planning import joint_goal_trajectory

# 'pd_gravity' defaults: omega_n = 10 rad/s, zeta = 1 scaled by M_jj at the ready pose
# (joint_control.diagonal_pd_gains), N m/rad and N m s/rad
_PD_KP = [172.0, 247.0, 52.3, 53.7, 1.26, 0.876, 0.1]
_PD_KD = [34.3, 49.4, 10.5, 10.7, 0.253, 0.175, 0.02]

MODES = ('joint', 'endpoint_position', 'endpoint_force')   # as the endpoint controller's

PARAMETERS = {
    'thread_priority': Param(0, 'SCHED_FIFO priority of the process, 1..99 (ros2_control '
                             "convention); 0 = normal scheduling", priority),
    'robot_description': Param('iiwa', "URDF: 'iiwa', 'planar_2dof' or a file path"),
    'tip_frame': Param(IIWA_TIP_FRAME, 'endpoint frame of the URDF'),
    'joints': Param(list(IIWA_JOINTS), 'joint names, in command order'),
    'command_interface': Param('position', 'command topic to publish on', one_of(*INTERFACES)),
    'max_input_gap': Param(0.25, 's of sim time between two joint states beyond which the '
                           'inputs count as stopped (a cut link, a stalled driver; the plant '
                           'holds after its command_timeout): the trajectory resumes where '
                           'it was instead of jumping ahead', positive, live=True),
    'mode': Param('joint', "which controller commands the plant: 'joint' (this one), "
                  "'endpoint_position' or 'endpoint_force' (the endpoint controller; this node "
                  'then stays idle)', one_of(*MODES)),
    'kp': Param([0.1] * 7, 'position interface: PID kp per joint (dimensionless)',
                finite_list(), live=True),
    'ki': Param([1.0] * 7, 'position interface: PID ki per joint, 1/s', finite_list(), live=True),
    'kd': Param([0.0] * 7, 'position interface: PID kd per joint, s', finite_list(), live=True),
    'velocity_kp': Param([10.0] * 7, 'velocity interface: PID kp per joint, 1/s',
                         finite_list(), live=True),
    'velocity_ki': Param([1.0] * 7, 'velocity interface: PID ki per joint, 1/s^2',
                         finite_list(), live=True),
    'velocity_kd': Param([0.0] * 7, 'velocity interface: PID kd per joint (dimensionless)',
                         finite_list(), live=True),
    'reference_omega_n': Param([10.0] * 7, 'position/velocity interfaces: natural frequency '
                               'of the reference model per joint, rad/s (0 = the desired '
                               'state goes straight to the motor)', finite_list(), live=True),
    'reference_zeta': Param(1.0, 'damping ratio of the reference model', positive, live=True),
    'integrate_below': Param(0.01, 'position/velocity interfaces: integrate a joint\'s error '
                             'only while its reference speed is below this, rad/s', positive,
                             live=True),
    'tau_f': Param([0.0] * 7, 'position/velocity interfaces: time constant of the PID\'s '
                   'derivative filter per joint, s (0 = no filter)', finite_list(), live=True),
    'anti_windup': Param('clamp', 'position/velocity interfaces: anti-windup of the PID at '
                         "the URDF's position/velocity limits: 'clamp' (conditional "
                         "integration), 'back_calculation' or 'none'",
                         one_of(*ANTI_WINDUP), live=True),
    'effort_law': Param('computed_torque', 'effort interface law', one_of(*EFFORT_LAWS)),
    'effort_kp': Param([100.0] * 7, "effort 'computed_torque'/'inertia_pd' stiffness per "
                       'joint, 1/s^2 (times M(q))', finite_list(), live=True),
    'effort_kd': Param([20.0] * 7, "effort 'computed_torque'/'inertia_pd' damping per joint, "
                       '1/s (times M(q))', finite_list(), live=True),
    'pd_kp': Param(list(_PD_KP), "effort 'pd_gravity' (3.6) stiffness per joint, N m/rad",
                   finite_list(), live=True),
    'pd_kd': Param(list(_PD_KD), "effort 'pd_gravity' damping per joint, N m s/rad",
                   finite_list(), live=True),
    'path_tolerance': Param([0.0] * 7, 'largest position error per joint while moving, rad '
                            '(constraints.<joint>.trajectory; 0 = not enforced)',
                            finite_list(), live=True),
    'goal_tolerance': Param([0.0] * 7, 'largest position error per joint at the goal, rad '
                            '(constraints.<joint>.goal; 0 = not enforced)', finite_list(),
                            live=True),
    'stopped_velocity_tolerance': Param(0.01, 'largest velocity error at the goal, rad/s '
                                        '(0 = not enforced)', non_negative, live=True),
    'goal_time': Param(0.0, 's after the last point by which the goal tolerances must hold '
                       '(0 = wait for ever)', non_negative, live=True),
    'allow_partial_joints_goal': Param(False, 'accept trajectories for a subset of joints'),
    'allow_nonzero_velocity_at_trajectory_end': Param(False, 'accept a moving last point'),
    'open_loop_control': Param(False, 'start new trajectories from the last desired state '
                               'instead of the measured one'),
    'max_trajectory_duration': Param(3600.0, 'longest trajectory accepted (time_from_start '
                                     'of its last point), s: a longer one is refused', positive,
                                     live=True),
    'allow_trajectory_replacement': Param(True, 'a trajectory stamped in the future waits '
                                          'for its stamp while the current one goes on'),
    'accept_goal_joints': Param(False, 'also take /goal_joints directly (off in the full '
                                'graph, where the planner takes them)'),
    'max_velocity': Param([1.0] * 7, 'direct /goal_joints moves: speed limit per joint, rad/s',
                          finite_list(), live=True),
    'max_acceleration': Param([2.0] * 7, 'direct /goal_joints moves: acceleration limit per '
                              'joint, rad/s^2', finite_list(), live=True),
    'step_overshoot_max': Param(5.0, 'step-response spec: largest overshoot, %',
                                non_negative),
    'step_settling_time_max': Param(1.0, 'step-response spec: largest 2 % settling time, s',
                                    positive),
}

_PER_JOINT = ('kp', 'ki', 'kd', 'velocity_kp', 'velocity_ki', 'velocity_kd',
              'reference_omega_n', 'tau_f', 'effort_kp', 'effort_kd', 'pd_kp', 'pd_kd',
              'path_tolerance', 'goal_tolerance', 'max_velocity', 'max_acceleration')


def raw_trajectory(msg):
    """trajectory_msgs/JointTrajectory -> :class:`RawTrajectory` (plain data)."""
    points = [(seconds(p.time_from_start), list(p.positions), list(p.velocities),
               list(p.accelerations), list(p.effort)) for p in msg.points]
    return RawTrajectory(tuple(msg.joint_names), seconds(msg.header.stamp), points)


def check_parameters(p):
    """The cross-checks of the parameters, at start and on every live change."""
    n = len(p.joints)
    for name in _PER_JOINT:
        if len(getattr(p, name)) != n:
            raise ParameterError(f'parameter {name!r} has {len(getattr(p, name))} '
                                 f'values; expected {n} (one per joint)')
    for name in ('max_velocity', 'max_acceleration'):
        if min(getattr(p, name)) <= 0:
            raise ParameterError(f'parameter {name!r} = {getattr(p, name)} is invalid; '
                                 'allowed: values > 0')


def control_params(p):
    """JointControlParams of the parameters (its own validation raises InputError)."""
    velocity = p.command_interface == 'velocity'
    return JointControlParams(
        p.command_interface, p.velocity_kp if velocity else p.kp,
        p.velocity_ki if velocity else p.ki, p.velocity_kd if velocity else p.kd,
        p.effort_law, p.effort_kp, p.effort_kd, p.pd_kp, p.pd_kd, p.reference_omega_n,
        p.reference_zeta, p.integrate_below, p.tau_f, p.anti_windup)


def tolerances(p):
    return Tolerances(p.path_tolerance, p.goal_tolerance, p.stopped_velocity_tolerance,
                      p.goal_time)


class JointController(Node):
    def __init__(self):
        super().__init__('joint_controller')
        self.p = p = declare_all(self, PARAMETERS, apply=self._apply)
        self.joints = list(p.joints)
        n = len(self.joints)
        check_parameters(p)
        self.model = RobotModel.from_urdf(resolve_urdf(p.robot_description), p.tip_frame,
                                          joint_names=self.joints)
        gains = control_params(p)
        self.law = JointTrackingController(gains, self.model)
        tol = tolerances(p)
        self.traj_exec = TrajectoryExecutor(n, tol, self.joints, p.open_loop_control,
                                           p.allow_trajectory_replacement)
        self.last_stamp = None
        self.last_q = None
        self.last_wall = None          # monotonic wall time of the latest state
        self.reader = JointStateReader(self.joints, self.get_logger())
        self.gains = gains
        self.diag = NodeDiagnostics(self, report=self._report)
        self.gaps = InputGaps(self.diag, self.get_logger())
        # one line a second per kind, however fast trajectories come (accepted ones too:
        # a script streaming them at 100 Hz would log every one)
        self.lines = KindThrottle()
        self.rate_in = self.diag.rate('joint_states in')
        self.rate_out = self.diag.rate('commands out')
        self.tick_timer = self.diag.tick_timer('tick')
        self.command = Float64ArrayWriter(n)
        if p.mode != 'joint':
            # idle: no subscription at all, so the plant's 500 Hz costs this node nothing
            self.get_logger().info(f'mode {p.mode!r}: the endpoint controller commands the '
                                   'plant; the joint controller stays idle')
            return
        self.pub = self.create_publisher(Float64MultiArray,
                                         COMMAND_TOPICS[p.command_interface], 10)
        # raw: the state is read from its CDR bytes (ros/cdr.py), no Python message per tick
        self.create_subscription(JointState, JOINT_STATES, self._on_state, 1, raw=True)
        self.create_subscription(JointTrajectory, JOINT_TRAJECTORY, self._on_trajectory, 10)
        if p.accept_goal_joints:
            self.create_subscription(JointState, GOAL_JOINTS, self._on_goal, 10)

    def _apply(self, new, changes):
        """Live tuning (ros/params.py): the start checks, then the law's gains (bumpless,
        JointTrackingController.set_params) and the tolerances; from the next tick on."""
        check_parameters(new)
        gains = control_params(new)
        tol = tolerances(new)
        self.law.set_params(gains)
        self.gains = gains
        self.traj_exec.tolerances = tol

    def _report(self):
        if self.p.mode != 'joint':
            return OK, f'idle (mode {self.p.mode})', {}
        if self.last_stamp is None:
            return WARN, 'no /joint_states yet', {}
        age = time.monotonic() - self.last_wall
        if age > self.p.max_input_gap:
            return WARN, f'no /joint_states for {age:.1f} s (stale input)', {}
        doing = ('executing a trajectory' if self.traj_exec.active else
                 'waiting for a trajectory to start' if self.traj_exec.waiting else 'holding')
        return OK, f'{self.p.command_interface} interface, {doing}', {}

    def _log_step_spec(self, q):
        pred = predicted_step_metrics(self.gains, np.diag(self.model.mass_matrix(q)))
        law = self.p.effort_law if self.p.command_interface == 'effort' else 'PID + reference'
        spec = (f'step spec: overshoot <= {self.p.step_overshoot_max:g} %, settling (2 %) <= '
                f'{self.p.step_settling_time_max:g} s')
        known = [m for m in pred if m is not None]
        if not known:
            self.get_logger().info(f'{self.p.command_interface} interface, {law}; {spec}; no '
                                   'model prediction (the motor servo alone shapes a step)')
            return
        os_max = max(m.overshoot_percent for m in known)
        ts = [m.settling_time for m in known]
        ts_max = None if any(x is None for x in ts) else max(ts)
        line = (f'{self.p.command_interface} interface, {law}; {spec}; ideal response of these '
                f'gains: overshoot {os_max:.2f} %, settling '
                f'{"never" if ts_max is None else f"{ts_max:.3f} s"}')
        if ts_max is None or os_max > self.p.step_overshoot_max or \
                ts_max > self.p.step_settling_time_max:
            self.get_logger().warn(line + ': misses the spec')
        else:
            self.get_logger().info(line)

    # -- trajectories ----------------------------------------------------------------------
    def _hold_reference(self):
        q = self.traj_exec.desired_position()
        return q if q is not None else self.last_q

    def _on_trajectory(self, msg):
        if self.p.mode != 'joint':
            return
        if self.last_q is None:
            self.lines(self.get_logger().error,
                       'rejected trajectory: no /joint_states received yet')
            return
        try:
            raw = raw_trajectory(msg)
            self._check_duration(raw)
            traj = validate_trajectory(
                raw, joints=self.joints, now=self.last_stamp,
                hold=self._hold_reference(),
                allow_partial_joints_goal=self.p.allow_partial_joints_goal,
                allow_nonzero_velocity_at_trajectory_end=(
                    self.p.allow_nonzero_velocity_at_trajectory_end),
                lower=self.model.lower, upper=self.model.upper)
        except TrajectoryRejected as exc:
            self.lines(self.get_logger().error, f'rejected trajectory: {exc}')
            return
        self.traj_exec.set_trajectory(self._first_point_at_start(traj))

    def _first_point_at_start(self, traj):
        """A first point less than a tick after the trajectory's start is taken as at the
        start: interpolating from the present state over that time asked for an
        acceleration of ~1e8 rad/s^2 (50 ns to move 0.1 urad), whose feed-forward threw the
        reference, and the command, to a joint limit (0.58 rad of motion before the plant
        refused such steps). The point is commanded at once instead, through the reference
        model as any step is."""
        tick = self.gaps.period if self.gaps.period is not None else 0.002
        if not 0.0 < traj.t[0] < tick:
            return traj
        t = traj.t.copy()
        t[0] = 0.0
        return dataclasses.replace(traj, t=t)

    def _check_duration(self, raw):
        """TrajectoryRejected for a point after ``max_trajectory_duration`` (an int32 max
        in time_from_start was a 68-year trajectory) or a start further ahead."""
        limit = self.p.max_trajectory_duration
        if raw.start_time - self.last_stamp > limit:
            raise TrajectoryRejected(f'header.stamp is {raw.start_time:.6g} s, '
                                     f'{raw.start_time - self.last_stamp:.6g} s from now; '
                                     f'expected at most max_trajectory_duration {limit:g} s')
        for i, p in enumerate(raw.points):
            if p[0] > limit:       # NaN is validate_trajectory's to refuse
                raise TrajectoryRejected(f'points[{i}].time_from_start is {p[0]:.6g} s; '
                                         f'expected at most max_trajectory_duration '
                                         f'{limit:g} s')

    def _on_goal(self, msg):
        if self.p.mode != 'joint':
            return
        if self.last_q is None:
            self.lines(self.get_logger().error,
                       'rejected /goal_joints: no /joint_states received yet')
            return
        hold = self._hold_reference()
        try:
            raw, goal, T = joint_goal_trajectory(msg.name, msg.position, self.joints, hold,
                                                 self.p.max_velocity, self.p.max_acceleration,
                                                 self.model.lower, self.model.upper)
            traj = validate_trajectory(raw, joints=self.joints, now=self.last_stamp, hold=hold,
                                       lower=self.model.lower, upper=self.model.upper)
        except InputError as exc:       # PlanRejected, TrajectoryRejected
            self.lines(self.get_logger().error, f'rejected /goal_joints: {exc}')
            return
        self.traj_exec.set_trajectory(traj)
        self.lines(self.get_logger().info, f'new goal {np.round(goal, 4).tolist()} in '
                                           f'{T:.3f} s')

    def _reanchor(self, q):
        """The graph clock went back (InputGaps.went_back): the trajectory's times belong to
        the clock left behind, so it is given up and the last desired position held; this
        state is acted on as one period after the last (returned; None when not known)."""
        q_hold = self._hold_reference()
        self.traj_exec.hold(q_hold if q_hold is not None else q)
        return self.gaps.period

    # -- control tick ----------------------------------------------------------------------
    def _on_state(self, raw):
        t0 = self.tick_timer.start()
        self.rate_in.count()
        state = self.reader.read_raw(raw)
        if state is None:
            self.diag.add('dropped joint states (malformed)')
            return
        t, q, qd = state
        first = self.last_stamp is None
        dt = None if first else t - self.last_stamp
        if not first and dt <= 0:
            # a repeated or older state: nothing new to act on, unless older ones keep
            # coming (a clock reset, or the state acted on last was stamped ahead)
            if dt == 0 or not self.gaps.went_back(t, self.last_stamp, self.p.max_input_gap):
                return
            dt = self._reanchor(q)
            first = dt is None
        law_dt = dt
        if not first:
            pause, law_dt = self.gaps.gap(dt, self.p.max_input_gap)
            if pause:
                self.traj_exec.pause(pause)
            else:
                self.gaps.update(dt)     # a gap (or a jump ahead) is not skipped states
        self.last_stamp, self.last_q = t, q
        self.last_wall = time.monotonic()
        sample = self.traj_exec.update(t, q, qd)
        for event, message in sample.events:
            log = self.get_logger().info if event in ('accepted', 'succeeded') else \
                self.get_logger().error
            self.lines(log, message)
        if first:
            self._log_step_spec(q)
            return
        # the law acts on the measured interval between the states (a late or lost tick
        # makes dt longer), never on the nominal period (after a gap: one period)
        self.pub.publish(self.command.encode(
            self.law.update(sample.q, sample.qd, sample.qdd, q, qd, law_dt)))
        self.rate_out.count()
        self.tick_timer.stop(t0)


def main(args=None):
    return run_node(JointController, args)


if __name__ == '__main__':
    sys.exit(main())

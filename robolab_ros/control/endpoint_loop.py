"""The endpoint controller's loop: what it keeps between ticks, and what a tick does.

:class:`EndpointController` is one law, one tick. Around it a running robot needs state and
policy that are not the law: where the reference comes from (the pose measured at the first
state, a trajectory that starts at its stamp, or one that arrived before the first state),
the wrench reference in the frame it was given in, the wrist-sensor reading and its age, and
the safety rule for a lost sensor. :class:`EndpointLoop` holds all of it, so the
``endpoint_controller`` node only converts messages and publishes, and every rule here is
testable without DDS.

Safety rule (INTERFACES.md "Bad input"): in ``endpoint_force`` mode a sensor reading older
than ``wrench_timeout`` s (or none yet) turns the force axes into position axes holding the
pose of the moment the reading went stale -- a second controller of the same gains in
``endpoint_position`` mode takes over from the first one's command state, and hands it back
when readings come again, so a lost sensor never makes the arm push blindly and the command
does not jump at either switch.

Where F_m comes from (``wrench_source``): ``'sensor'``, the wrist F/T reading
(:meth:`EndpointLoop.set_sensor_reading`, turned into the wrench on the environment by
:func:`~robolab_ros.control.endpoint_control.wrench_on_environment`), or ``'joint_torques'``,
the estimate F = J^-T (tau_m - C(q, qd) qd - G(q)) (4.9) from the measured joint torques that
come with each state (:func:`~robolab_ros.manipulator.wrench.endpoint_wrench_from_torques`,
same sign, frame and reference point). M(q) qdd is left out of the model torque: it needs a
differentiated qd, whose noise at 500 Hz costs more than the term is worth (in simulation,
the table scenario on the velocity interface held 10 N to within 0.05 N without it, and
swung by 6.6 N RMS with a finite-difference qdd). The estimate is as fresh as
the last state that carried valid efforts; the stale rule above holds for it as for the
sensor. :func:`check_wrench_source` says which command interfaces it may close a force loop
on.
"""

from dataclasses import dataclass, replace
from typing import Optional

import numpy as np

from robolab_ros.control.endpoint_control import (EndpointCommand, EndpointControlParams,
                                                  EndpointController, wrench_on_environment)
from robolab_ros.errors import InputError
from robolab_ros.manipulator.inverses import thin_svd
from robolab_ros.manipulator.wrench import endpoint_wrench_from_torques
from robolab_ros.trajectories.endpoint import CartesianReference, TimedTrajectory

WRENCH_SOURCES = ('sensor', 'joint_torques')


def check_wrench_source(source, interface):
    """Raise InputError, with the reason, when F_m cannot come from ``source`` on a robot of
    the command ``interface`` (``'position'``, ``'velocity'`` or ``'effort'``).

    ``'joint_torques'`` needs torques that measure the contact, and a force loop that stays
    stable when closed on them:

    - effort (a torque-controlled motor): the effort a plant reports is the torque it was
      commanded (the PyBullet plant publishes exactly that; a real drive's torque tracks its
      command), so J^-T (tau - G) at rest is the law's own last command: (3.13) would act on
      its output, not on the contact (with K_F = 1, F_k = 2 F_r - F_(k-1), an undamped
      oscillation);
    - position: the effort is the position servo's torque, which at rest measures the contact
      (0.01 N RMS against the wrist sensor in the table scenario) but in motion is the servo
      accelerating the arm toward the integrated command. On the plant's default rigid servo
      (PyBullet's constraint motor) (3.16) closed on it at the shipped K_F = 0.002 m/(N s)
      diverged to hundreds of N within 0.1 s (0.0005 held); on the plant's finite servo
      (``motor_loop: finite``, a PD of 60 rad/s) it held 10 N to 0.01 N, in process. A
      controller cannot tell the two apart, so it is refused rather than left to the plant;
    - velocity: the velocity motor's torque; the table scenario holds 10 N on it.
    """
    if source not in WRENCH_SOURCES:
        raise InputError(f'wrench_source {source!r}; expected one of {WRENCH_SOURCES}')
    if source == 'joint_torques' and interface == 'effort':
        raise InputError("wrench_source 'joint_torques' with command_interface 'effort': the "
                         'effort of a torque-controlled motor is its command, not a '
                         'measurement of the contact (J^-T (tau - G) would be the force law\'s '
                         "own output); use 'sensor', or a position-controlled robot on the "
                         "'velocity' interface")
    if source == 'joint_torques' and interface == 'position':
        raise InputError("wrench_source 'joint_torques' with command_interface 'position': the "
                         "position servo's torque follows the integrated command, and the "
                         "force loop (3.16) closed on it diverges at the shipped gains; use "
                         "'sensor', or the 'velocity' interface")


@dataclass
class EndpointTick:
    """What one :meth:`EndpointLoop.update` did."""

    T: np.ndarray                      # the endpoint pose to publish (measured, 4x4)
    reference: CartesianReference      # the reference the law acted on
    command: Optional[EndpointCommand]  # None on the first state (no interval yet)
    wrench: Optional[np.ndarray]       # F_m (6,), base frame, or None (no fresh reading)
    sensor_lost: bool = False          # True on the tick the F/T reading went stale


class EndpointLoop:
    """State and policy of the endpoint controller between ticks (see the module docstring).

    Parameters
    ----------
    model : robolab_ros.manipulator.model.RobotModel
    params : EndpointControlParams
    wrench_timeout : float
        s of sim time after which a wrist-sensor reading (or a joint-torque estimate) is
        stale.
    wrench_source : {'sensor', 'joint_torques'}
        Where F_m comes from (module docstring, :func:`check_wrench_source`).
    """

    def __init__(self, model, params: EndpointControlParams, wrench_timeout,
                 wrench_source='sensor'):
        check_wrench_source(wrench_source, params.interface)
        self.wrench_source = wrench_source
        self._from_torques = wrench_source == 'joint_torques'
        self.model = model
        self.params = params
        self.wrench_timeout = float(wrench_timeout)
        self.ctrl = EndpointController(model, params)
        # the torque laws with full dynamics need Jdot qd from the tick's kinematics pass
        self._full = params.interface == 'effort' and params.dynamics == 'full' and \
            params.mode != 'joint'
        self._hold_ctrl = EndpointController(model, replace(params, mode='endpoint_position'))
        self.last_t = None                 # stamp (s) of the latest state acted on
        self.q = None                      # its joint positions
        self.trajectory = None             # TimedTrajectory being followed
        self._pending = None               # (trajectory, t_start) that came before any state
        self._hold = None                  # CartesianReference held without a trajectory
        self._stale_hold = None            # reference frozen while the F/T reading is stale
        self.wrench_reference = np.zeros(6)
        self._ft = None                    # (stamp s, frame, force (3,), torque (3,))
        self._estimate = None              # (stamp s, F_m (6,)) from the joint torques

    def set_params(self, params, wrench_timeout=None):
        """Live tuning: new gains and limits (an :class:`EndpointControlParams` of the same
        structure, see :meth:`EndpointController.set_params`) and optionally a new
        ``wrench_timeout`` s, from the next tick on. Both controllers (the law's and the
        stale-sensor hold) take them without losing their command state; the reference,
        the trajectory and the sensor reading go on. Raises InputError (nothing changed)
        when the controllers refuse them."""
        hold = replace(params, mode='endpoint_position')
        timeout = self.wrench_timeout if wrench_timeout is None else float(wrench_timeout)
        if not timeout > 0:
            raise InputError(f'wrench_timeout must be > 0 s; got {timeout}')
        ctrl_old = self.ctrl.params
        self.ctrl.set_params(params)
        try:
            self._hold_ctrl.set_params(hold)
        except InputError:
            self.ctrl.set_params(ctrl_old)
            raise
        self.params = params
        self.wrench_timeout = timeout

    # -- inputs ----------------------------------------------------------------------------
    def start_trajectory(self, trajectory, t_start):
        """Follow ``trajectory`` (an EndpointTrajectory) from ``t_start`` s, or from the next
        state when ``t_start`` <= 0. It starts from the present reference (so an earlier
        first point is reached smoothly). Returns the start time, or None when no state has
        come yet (it then starts with the first one)."""
        if self.last_t is None:
            self._pending = (trajectory, t_start)
            return None
        t0 = t_start if t_start > 0 else self.last_t
        current = self._reference(max(t0, self.last_t))
        self.trajectory = TimedTrajectory(trajectory, t0, start_reference=current)
        self._stale_hold = None
        return t0

    def set_wrench_reference(self, wrench, frame):
        """The wrench (6,) the endpoint should exert, in ``'base'`` or ``'tip'`` frame (the
        tip frame needs a state, to rotate it). Raises InputError naming the bad value."""
        F = np.asarray(wrench, dtype=float)
        if F.shape != (6,) or not np.all(np.isfinite(F)):
            raise InputError(f'wrench {F.tolist()}: expected six finite numbers')
        if frame == 'base':
            self.wrench_reference = F
        elif frame == 'tip':
            if self.q is None:
                raise InputError('a wrench reference in the tip frame needs a joint state '
                                 'first (to rotate it into the base frame)')
            R = self.model.fk(self.q)[:3, :3]
            self.wrench_reference = np.concatenate([R @ F[:3], R @ F[3:]])
        else:
            raise InputError(f"frame {frame!r}: expected 'base' or 'tip'")
        return self.wrench_reference

    def set_sensor_reading(self, stamp, frame, force, torque):
        """A wrist-sensor reading (the wrench the environment exerts on the tool, in the
        model frame ``frame``) stamped ``stamp`` s. Raises InputError for a non-finite
        reading, a frame the model lacks, or a loop whose F_m comes from the joint torques."""
        if self._from_torques:
            raise InputError("a wrist-sensor reading, but wrench_source is 'joint_torques'")
        f, m = np.asarray(force, dtype=float), np.asarray(torque, dtype=float)
        if not (np.all(np.isfinite(f)) and np.all(np.isfinite(m))):
            raise InputError(f'non-finite wrench {f.tolist()} {m.tolist()}')
        self.model.frame_id(frame)        # InputError naming the frame
        self._ft = (float(stamp), frame, f, m)

    def pause(self, seconds):
        """The states stopped for ``seconds`` while the plant held (a cut link, a stalled
        driver): the trajectory's clock stops over the gap, so the motion resumes where it
        was instead of jumping ahead by the gap (the node calls this before the state that
        ends the gap, and passes that state's interval as one period: :meth:`update`'s
        ``dt``)."""
        if self.trajectory is not None and seconds > 0:
            self.trajectory.pause(seconds)

    def restart_clock(self):
        """The graph clock went back (a reset, or the state acted on last was stamped ahead
        of it): the trajectory's times belong to the clock left behind, so it is given up
        and the next state is taken as a first one (its pose held)."""
        self.trajectory = None
        self._pending = None
        self.last_t = None

    # -- the tick --------------------------------------------------------------------------
    @property
    def sensor_stale(self):
        return self._stale_hold is not None

    def _reference(self, t):
        if self._stale_hold is not None:
            return self._stale_hold
        if self.trajectory is not None:
            return self.trajectory.sample(t)
        return self._hold

    def _measured_wrench(self, q, T, t):
        if self._from_torques:
            if self._estimate is None or t - self._estimate[0] > self.wrench_timeout:
                return None
            return self._estimate[1]
        if self._ft is None:
            return None
        stamp, frame, f, m = self._ft
        if t - stamp > self.wrench_timeout:
            return None
        # the sensor frame from the placements of this tick's kinematics pass at q
        return wrench_on_environment(self.model._placed_frame_pose(q, frame), T[:3, 3], f, m)

    def update(self, t, q, qd, effort=None, dt=None):
        """One tick on the state stamped ``t`` s; None for a state not newer than the last.
        The law acts on the measured interval since the last state, not a nominal period.

        ``effort`` (n,), N m: the measured joint torques of this state; with
        ``wrench_source='joint_torques'`` they give F_m (4.9) (None: the last estimate
        stays, until it is stale). Ignored with the sensor. A malformed effort raises
        InputError before anything changes. ``dt``: the interval the law integrates over,
        when not the one since the last state (after a gap, :meth:`pause`)."""
        if self.last_t is not None and t <= self.last_t:
            return None
        # one kinematics pass at q for the tick: the pose (and the sensor frame's, below),
        # and the J (and Jdot qd) the law's tick reuses
        if self._full:
            T, J, jdq = self.model.endpoint_state(q, qd)
        else:
            (T, J), jdq = self.model.endpoint_state(q), None
        svd = None
        if self._from_torques and effort is not None:
            svd = thin_svd(J)
            est = endpoint_wrench_from_torques(self.model, q, effort, qd, dls=self.params.dls,
                                               J=J, svd=svd)                   # (4.9)
            self._estimate = (t, est.wrench)
        kinematics = (T, J, svd) if jdq is None else (T, J, svd, jdq)
        if self.last_t is None:
            dt = None
        elif dt is None:
            dt = t - self.last_t
        self.last_t, self.q = t, q
        if dt is None:
            self._hold = CartesianReference.hold(T)
            if self._pending is not None:
                self.start_trajectory(*self._pending)
                self._pending = None
        ref = self._reference(t)
        ctrl = self.ctrl
        F_m = self._measured_wrench(q, T, t)
        lost = False
        if self.params.mode == 'endpoint_force' and F_m is None:
            if self._stale_hold is None:
                lost = True
                self._stale_hold = ref = CartesianReference.hold(T)
                self._hold_ctrl.q_command = self.ctrl.q_command
                self._hold_ctrl.qdot_command = self.ctrl.qdot_command
            ctrl = self._hold_ctrl
        elif self._stale_hold is not None and F_m is not None:
            self.ctrl.q_command = self._hold_ctrl.q_command
            self.ctrl.qdot_command = self._hold_ctrl.qdot_command
            self._stale_hold = None
            self._hold = CartesianReference.hold(T)
            if self.trajectory is not None and self.trajectory.finished(t):
                self.trajectory = None
            ref = self._reference(t)
        if dt is None:
            return EndpointTick(T, ref, None, F_m, lost)
        out = ctrl.update(q, qd, dt, ref, self.wrench_reference, F_m, kinematics)
        return EndpointTick(out.T, ref, out, F_m, lost)

    def status(self):
        """One phrase for diagnostics: what the loop is doing."""
        if self.last_t is None:
            return 'no joint state yet'
        if self._stale_hold is not None:
            what = 'joint-torque estimate' if self._from_torques else 'force/torque reading'
            return f'holding the pose ({what} stale)'
        return 'following a trajectory' if self.trajectory is not None else 'holding the pose'

"""Lateral vehicle control (L10 10.2, 10.4): Stanley, path and preview control, LQR.

The laws take the errors of the vehicle against a path; the path and the projection that
gives them are in :mod:`robolab_ros.vehicle.path`.

Conventions
-----------
Used by every function here, by the projection of :mod:`robolab_ros.vehicle.path` and by the
error model of :mod:`robolab_ros.vehicle.bicycle`:

- ``y_e`` (m): signed lateral offset of the vehicle's reference point from the path, positive
  when the vehicle is LEFT of the path (seen in the path's direction of travel).
- ``psi_e`` (rad): heading error psi_vehicle - psi_path, wrapped to (-pi, pi].
- ``kappa`` (1/m): path curvature, positive for a left (counter-clockwise) turn; R = 1/kappa.
- ``delta`` (rad): road-wheel steering angle, positive to the left.
- ``u`` (m/s): forward speed.

The notes define y_e = y_des - y (10.3) and psi_e = psi_des - psi (10.4), the negatives of
these. Every law keeps the notes' gains positive and flips the sign of the error terms:
Stanley (10.5) delta = -psi_e - atan(k y_e / u); the path controller (10.15)-(10.16)
delta = -k_y (y_e + x_la psi_e) + delta_ff; the preview controller (10.17)
delta = -k_ym y_m.

Every law returns a :class:`SteerCommand`: delta clipped to +-max_steer, the unclipped value
and a ``saturated`` flag, so that no clipping goes unreported.

Example
-------
Stanley with k = 2.5 1/s, 1 m/s softening, vehicle 0.1 m left of a straight path and aligned
with it at 2 m/s: steer right by atan(2.5 * 0.1 / 3).

>>> cmd = stanley_steer(StanleyParams(k=2.5, k_soft=1.0, wheelbase=0.325, max_steer=0.6),
...                     y_e=0.1, psi_e=0.0, u=2.0)
>>> round(cmd.delta, 6), cmd.saturated
(-0.083141, False)
"""

import math
from dataclasses import dataclass

import numpy as np

from robolab_ros.errors import InputError, check_finite, check_finite_scalars
from robolab_ros.vehicle.path import wrap_angle

G = 9.81


# ---------------------------------------------------------------------------------------------
# shared pieces
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SteerCommand:
    """The output of a lateral control law.

    Attributes
    ----------
    delta : float
        Steering angle (rad), clipped to +-max_steer.
    delta_unclipped : float
        The law's value before clipping (rad).
    saturated : bool
        True when the clip was active.
    delta_fb, delta_ff : float
        Feedback and feedforward parts of ``delta_unclipped`` (rad) (10.11).
    mode : str
        The law that produced it: 'stanley', 'path', 'preview', 'lqr', 'hold'.
    """

    delta: float
    delta_unclipped: float
    saturated: bool
    delta_fb: float
    delta_ff: float
    mode: str


def _command(delta_fb, delta_ff, max_steer, mode):
    raw = float(delta_fb + delta_ff)
    delta = min(max(raw, -max_steer), max_steer)
    return SteerCommand(delta=delta, delta_unclipped=raw, saturated=delta != raw,
                        delta_fb=float(delta_fb), delta_ff=float(delta_ff), mode=mode)


def _check_params(obj, positive=(), nonneg=()):
    name = type(obj).__name__
    for f in positive + nonneg:
        val = getattr(obj, f)
        check_finite(f'{name}.{f}', val)
        if f in positive and not val > 0:
            raise InputError(f'{name}.{f} must be > 0; got {val}')
        if f in nonneg and val < 0:
            raise InputError(f'{name}.{f} must be >= 0; got {val}')


# ---------------------------------------------------------------------------------------------
# Stanley (10.5, corrected)
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class StanleyParams:
    """Gains of the Stanley law (10.5).

    Attributes
    ----------
    k : float
        Cross-track gain (1/s): k y_e / u is an angle.
    k_soft : float
        Softening speed (m/s) added to u, so the law is defined (and bounded) at u -> 0.
    wheelbase : float
        Distance (m) from the pose's reference point to the front axle, where Stanley measures
        y_e (:meth:`Stanley.front_axle`).
    max_steer : float
        Steering limit (rad).
    """

    k: float
    k_soft: float
    wheelbase: float
    max_steer: float

    def __post_init__(self):
        _check_params(self, positive=('k', 'k_soft', 'max_steer'), nonneg=('wheelbase',))


def stanley_steer(params, y_e, psi_e, u):
    """The Stanley law (10.5), corrected: delta = -psi_e - atan(k y_e / (k_soft + |u|)).

    The notes print y_e in the denominator (DESIGN.md erratum); the speed belongs there, with
    the softening speed added. Signs follow this module's conventions.

    Parameters
    ----------
    params : StanleyParams
    y_e : float
        Lateral offset of the FRONT AXLE from the path (m), left positive.
    psi_e : float
        Heading error psi - psi_path (rad).
    u : float
        Forward speed (m/s).
    """
    check_finite_scalars(y_e=y_e, psi_e=psi_e, u=u)
    fb = -wrap_angle(psi_e) - math.atan(params.k * y_e / (params.k_soft + abs(u)))
    return _command(fb, 0.0, params.max_steer, 'stanley')


class Stanley:
    """Stanley steering (10.5) as a controller object (stateless; ``reset`` does nothing)."""

    def __init__(self, params):
        if not isinstance(params, StanleyParams):
            raise InputError(f'params must be StanleyParams; got {type(params).__name__}')
        self.params = params

    def reset(self):
        """No state to reset."""

    def front_axle(self, x, y, psi):
        """Front-axle point (m) of a pose (x, y, psi) referenced ``wheelbase`` behind it."""
        L = self.params.wheelbase
        return x + L * math.cos(psi), y + L * math.sin(psi)

    def update(self, y_e, psi_e, u, dt=0.0):
        """Steering command for front-axle errors y_e (m), psi_e (rad) at speed u (m/s)."""
        return stanley_steer(self.params, y_e, psi_e, u)


# ---------------------------------------------------------------------------------------------
# path controller with feedforward (10.11)-(10.16)
# ---------------------------------------------------------------------------------------------

def curvature_feedforward(kappa, u, wheelbase, k_us, g=G):
    """Steady-state cornering steer (rad) of (10.14): (L + K_us u^2 / g) kappa.

    (L / u + K_us u / g) psi_ref_dot with psi_ref_dot = u kappa; the notes drop the g
    (DESIGN.md erratum). K_us (rad) from (9.54) or identified from circle runs.
    """
    return (wheelbase + k_us * u * u / g) * kappa


@dataclass(frozen=True)
class PathControllerParams:
    """Gains of the path controller (10.15)-(10.16) and its feedforward (10.13)-(10.14).

    Attributes
    ----------
    k_y : float
        Lateral-error gain k_ye (rad/m).
    x_la : float
        Look-ahead distance (m); the heading gain is k_psi = k_y x_la (10.16).
    wheelbase : float
        L (m) of (10.14).
    k_us : float
        Understeer gradient (rad) of (10.14).
    max_steer : float
        Steering limit (rad).
    beta_lr, beta_k : float
        Steady-state sideslip model beta_ss = (beta_lr - beta_k u^2) kappa (rad) for the
        sideslip term of (10.13), delta_ff = delta_ssc - k_psi beta_ssc; for the linear
        bicycle beta_lr = lr (m) and beta_k = m lf / (L C_alpha_r) (s^2/m). Both 0 (the
        default) gives the camera-only (10.14), which ignores the sideslip as the notes say is
        common; with x_la > 0 the steady lateral error on a curve is then x_la beta_ss, not 0.
    g : float
        m/s^2.
    """

    k_y: float
    x_la: float
    wheelbase: float
    k_us: float
    max_steer: float
    beta_lr: float = 0.0
    beta_k: float = 0.0
    g: float = G

    def __post_init__(self):
        _check_params(self, positive=('k_y', 'wheelbase', 'max_steer', 'g'),
                      nonneg=('x_la', 'beta_lr', 'beta_k'))
        check_finite('PathControllerParams.k_us', self.k_us)

    @classmethod
    def from_vehicle(cls, vehicle, k_y, x_la, sideslip_feedforward=True, max_steer=None):
        """Parameters for ``vehicle`` (a :class:`~robolab_ros.vehicle.bicycle.VehicleParams`):
        its L, K_us, steering limit and, with ``sideslip_feedforward``, its beta_ss model."""
        bl, bk = 0.0, 0.0
        if sideslip_feedforward:
            bl = vehicle.lr
            bk = vehicle.m * vehicle.lf / (vehicle.L * vehicle.c_alpha_r)
        return cls(k_y=k_y, x_la=x_la, wheelbase=vehicle.L, k_us=vehicle.K_us,
                   max_steer=vehicle.max_steer if max_steer is None else max_steer,
                   beta_lr=bl, beta_k=bk, g=vehicle.g)

    @property
    def k_psi(self):
        """Heading-error gain k_psi = k_y x_la (rad/rad) of (10.16)."""
        return self.k_y * self.x_la


def path_feedforward(params, kappa, u):
    """Feedforward (rad) of (10.13): (10.14) minus k_psi beta_ss (the sideslip term is zero
    unless the params carry a sideslip model)."""
    beta_ss = (params.beta_lr - params.beta_k * u * u) * kappa
    return curvature_feedforward(kappa, u, params.wheelbase, params.k_us, params.g) \
        - params.k_psi * beta_ss


def path_steer(params, y_e, psi_e, kappa, u):
    """The path controller (10.15)-(10.16) with feedforward (10.13)-(10.14).

    delta = -k_y (y_e + x_la psi_e) + delta_ff: the lateral error is taken at a virtual point
    x_la ahead of the reference point. With the sideslip term in delta_ff the steady-state
    lateral error on a constant-radius curve of the linear bicycle is zero (10.4).

    Parameters
    ----------
    params : PathControllerParams
    y_e : float
        Lateral offset of the CoG from the path (m), left positive.
    psi_e : float
        psi - psi_path (rad).
    kappa : float
        Path curvature at the projection (1/m).
    u : float
        Forward speed (m/s).
    """
    check_finite_scalars(y_e=y_e, psi_e=psi_e, kappa=kappa, u=u)
    fb = -params.k_y * (y_e + params.x_la * wrap_angle(psi_e))
    return _command(fb, path_feedforward(params, kappa, u), params.max_steer, 'path')


class PathController:
    """The path controller (10.15)-(10.16) as a controller object (stateless)."""

    def __init__(self, params):
        if not isinstance(params, PathControllerParams):
            raise InputError(f'params must be PathControllerParams; got {type(params).__name__}')
        self.params = params

    def reset(self):
        """No state to reset."""

    def update(self, y_e, psi_e, kappa, u, dt=0.0):
        """Steering command from y_e (m), psi_e (rad), kappa (1/m), u (m/s)."""
        return path_steer(self.params, y_e, psi_e, kappa, u)


# ---------------------------------------------------------------------------------------------
# single-point preview (10.17)-(10.18)
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class PreviewParams:
    """Gain of the single-point preview controller (10.17).

    Attributes
    ----------
    k_ym : float
        Gain on the look-ahead lateral error (rad/m).
    x_la : float
        Look-ahead distance (m) at which y_m is measured (e.g. the headway to the lead
        vehicle); used by :func:`preview_offset`.
    max_steer : float
        Steering limit (rad).
    """

    k_ym: float
    x_la: float
    max_steer: float

    def __post_init__(self):
        _check_params(self, positive=('k_ym', 'x_la', 'max_steer'))


def preview_offset(y_e, psi_e, kappa, x_la):
    """Look-ahead lateral error y_m (m) of (10.18): y_e + x_la sin(psi_e) + y_road.

    The vehicle's look-ahead point x_la ahead, relative to the road at that distance; y_road =
    -kappa x_la^2 / 2 is the road's own lateral offset there (the notes' y_road, with this
    module's signs: a left curve puts the road to the left, making y_m negative).
    """
    return y_e + x_la * math.sin(psi_e) - 0.5 * kappa * x_la * x_la


def preview_offset_from_target(target_y_body):
    """y_m (m) from a measured target's lateral position in the vehicle frame (m, left +).

    The radar/camera fusion of 10.4.1 measures the lead vehicle at (x, y) in ``base_link``;
    the vehicle's look-ahead point is left of the target by -y.
    """
    return -float(target_y_body)


def preview_steer(params, y_m):
    """The single-point preview law (10.17): delta = -k_ym y_m, no feedforward (10.4.3)."""
    check_finite_scalars(y_m=y_m)
    return _command(-params.k_ym * y_m, 0.0, params.max_steer, 'preview')


class PreviewController:
    """The single-point preview controller (10.17)-(10.18) (stateless)."""

    def __init__(self, params):
        if not isinstance(params, PreviewParams):
            raise InputError(f'params must be PreviewParams; got {type(params).__name__}')
        self.params = params

    def reset(self):
        """No state to reset."""

    def update(self, y_m, dt=0.0):
        """Steering command from the look-ahead lateral error y_m (m)."""
        return preview_steer(self.params, y_m)


# ---------------------------------------------------------------------------------------------
# bumpless automatic switch between path and preview control (10.4.1)
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class SwitchParams:
    """Switching logic between path and preview control (10.4.1).

    Attributes
    ----------
    t_return : float
        Hysteresis (s): path measurements must be available without a gap for this long
        before control returns from preview to path. Loss of the path measurements switches
        to preview at once (there is nothing to compute the path law from).
    t_blend : float
        Bumpless transfer (s): at a switch the difference between the last command and the
        new law's first value is kept as an offset that fades linearly to zero over t_blend.
    max_steer : float
        Steering limit (rad).
    """

    t_return: float = 0.5
    t_blend: float = 0.5
    max_steer: float = 0.6

    def __post_init__(self):
        _check_params(self, positive=('max_steer',), nonneg=('t_return', 't_blend'))


class AutoSwitchController:
    """Path control when the lane is measured, preview control otherwise; bumpless, hysteretic.

    Modes: 'path', 'preview', and 'hold' (neither measurement: the last command is held and
    reported as such). The returned command's ``mode`` names the active law; ``switches``
    counts mode changes.

    Parameters
    ----------
    path : PathController
    preview : PreviewController
    params : SwitchParams
    """

    def __init__(self, path, preview, params=SwitchParams()):
        if not isinstance(path, PathController) or not isinstance(preview, PreviewController):
            raise InputError('AutoSwitchController needs a PathController and a '
                             f'PreviewController; got {type(path).__name__}, '
                             f'{type(preview).__name__}')
        self.path, self.preview, self.params = path, preview, params
        self.reset()

    def reset(self):
        """Forget the mode, the offset and the timers."""
        self.mode = None
        self.switches = 0
        self._t_path_ok = 0.0
        self._offset0 = 0.0
        self._t_since_switch = math.inf
        self._last = None

    @property
    def blend_offset(self):
        """The bumpless-transfer offset (rad) being added to the active law now."""
        tb = self.params.t_blend
        if tb <= 0 or self._t_since_switch >= tb:
            return 0.0
        return self._offset0 * (1.0 - self._t_since_switch / tb)

    def _choose(self, path_ok, preview_ok):
        if self.mode == 'path':
            if path_ok:
                return 'path'
            return 'preview' if preview_ok else 'hold'
        if self.mode == 'preview':
            if path_ok and (self._t_path_ok >= self.params.t_return or not preview_ok):
                return 'path'
            return 'preview' if preview_ok else 'hold'
        # first tick or hold
        if path_ok:
            return 'path'
        return 'preview' if preview_ok else 'hold'

    def update(self, dt, u, path_errors=None, y_m=None):
        """One control tick.

        Parameters
        ----------
        dt : float
            Time since the previous tick (s).
        u : float
            Forward speed (m/s).
        path_errors : tuple (y_e, psi_e, kappa) or None
            Lane measurements (m, rad, 1/m); None when the lane is not visible.
        y_m : float or None
            Look-ahead lateral error (m) (e.g. :func:`preview_offset_from_target`); None when
            no preceding vehicle is measured.
        """
        check_finite('dt (s)', dt)
        path_ok, preview_ok = path_errors is not None, y_m is not None
        self._t_path_ok = self._t_path_ok + dt if path_ok else 0.0
        self._t_since_switch += dt
        mode = self._choose(path_ok, preview_ok)
        if mode == 'path':
            law = self.path.update(*path_errors, u, dt)
        elif mode == 'preview':
            law = self.preview.update(y_m, dt)
        else:
            law = None
        if mode != self.mode:
            if self.mode is not None:
                self.switches += 1
            if law is not None and self._last is not None:
                self._offset0 = self._last.delta - law.delta_unclipped
                self._t_since_switch = 0.0
            self.mode = mode
        if law is None:
            last = 0.0 if self._last is None else self._last.delta
            cmd = _command(last, 0.0, self.params.max_steer, 'hold')
        else:
            cmd = _command(law.delta_fb + self.blend_offset, law.delta_ff,
                           self.params.max_steer, mode)
        self._last = cmd
        return cmd


# ---------------------------------------------------------------------------------------------
# LQR on the error model, gain-scheduled in u
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class LateralLQRParams:
    """Weights and speed grid of the gain-scheduled LQR on the error model (10.3)-(10.10).

    Attributes
    ----------
    q : tuple of 4 floats
        Diagonal state weights on (y_e, y_e_dot, psi_e, psi_e_dot) (1/m^2, s^2/m^2, 1/rad^2,
        s^2/rad^2).
    r : float
        Steering weight (1/rad^2).
    speeds : tuple of floats
        Increasing speed grid (m/s, > 0) at which the gains are computed (at configure time);
        between grid points they are interpolated linearly, outside it held at the end values.
    max_steer : float
        Steering limit (rad).
    dt : float
        Sample time (s) of a discrete design: 0 (the default) gives the continuous LQR
        (2.30)-(2.32); dt > 0 the discrete LQR on the zero-order-hold discretisation of the
        error model at dt (:func:`discrete_error_model`), for a controller ticking every dt.
    """

    q: tuple = (1.0, 0.0, 1.0, 0.0)
    r: float = 1.0
    speeds: tuple = (1.0, 2.0, 4.0, 7.0, 10.0, 15.0, 20.0, 25.0, 30.0, 40.0)
    max_steer: float = 0.6
    dt: float = 0.0

    def __post_init__(self):
        q = np.asarray(self.q, dtype=float)
        if q.shape != (4,) or not np.all(np.isfinite(q)) or np.any(q < 0):
            raise InputError(f'LateralLQRParams.q must be 4 finite weights >= 0; got {self.q}')
        sp = np.asarray(self.speeds, dtype=float)
        if sp.ndim != 1 or sp.size < 1 or not np.all(np.isfinite(sp)) or np.any(sp <= 0) \
                or np.any(np.diff(sp) <= 0):
            raise InputError('LateralLQRParams.speeds must be increasing speeds > 0 (m/s); '
                             f'got {self.speeds}')
        _check_params(self, positive=('r', 'max_steer'), nonneg=('dt',))


def discrete_error_model(vehicle, u, dt):
    """The error model (10.6)-(10.10) of ``vehicle`` at speed u (m/s), discretised with a
    zero-order hold over dt (s): x[k+1] = Ad x[k] + Bd delta[k] + Ed psi_des_dot[k].

    x = (y_e, y_e_dot, psi_e, psi_e_dot) (m, m/s, rad, rad/s) in this module's signs; the
    continuous model is :func:`robolab_ros.vehicle.bicycle.error_model` (the dynamic single
    track (9.80)-(9.81) written in the road errors, 10.3), discretised exactly by
    :meth:`~robolab_ros.control.lti.StateSpace.discretize` (2.7)-(2.8). Returns
    (Ad (4, 4), Bd (4, 1), Ed (4, 1)).
    """
    from robolab_ros.vehicle.bicycle import error_model

    Ad, B = error_model(vehicle, u).discretize(dt)
    return Ad, B[:, :1], B[:, 1:]


def error_model_steady_state(A, B1, B2, psi_des_dot):
    """The equilibrium of the error model on a constant curve: (x_ss (4,), delta_ss).

    Solves A x + B1 delta + B2 psi_des_dot = 0 (continuous (A, B1, B2) of
    :func:`robolab_ros.vehicle.bicycle.error_model_lpv`; a zero-order-hold discretisation has
    the same equilibria) with y_e = 0: the state the vehicle holds when it drives the curve
    exactly. For the linear bicycle psi_e = -beta_ss and delta_ss is (9.53).
    """
    M = np.hstack([A[:, 1:], B1])
    sol = np.linalg.solve(M, -B2[:, 0] * psi_des_dot)
    return np.r_[0.0, sol[:3]], float(sol[3])


def error_rates(v, r, u, psi_e, kappa, y_e=0.0):
    """Error rates (y_e_dot (m/s), psi_e_dot (rad/s)) from the vehicle's velocity (10.9)-(10.10).

    Exact path-frame kinematics: y_e_dot = u sin(psi_e) + v cos(psi_e) and
    psi_e_dot = r - kappa s_dot, s_dot = (u cos(psi_e) - v sin(psi_e)) / (1 - kappa y_e);
    to first order y_e_dot = v + u psi_e, psi_e_dot = r - u kappa.
    """
    s_dot = (u * math.cos(psi_e) - v * math.sin(psi_e)) / (1.0 - kappa * y_e)
    return u * math.sin(psi_e) + v * math.cos(psi_e), r - kappa * s_dot


class LateralLQR:
    """State-feedback LQR on the error model, delta = -K(u) x + delta_ff, scheduled in u.

    The gains K(u) (1x4) on x = (y_e, y_e_dot, psi_e, psi_e_dot), the full-state feedback of
    (10.12) with every gain chosen by the LQR, come from the L2 LQR
    (:func:`robolab_ros.control.lqr.lqr`) on (A(u), B1) of
    :func:`robolab_ros.vehicle.bicycle.error_model_lpv` (10.6)-(10.10) at each grid speed, or
    with ``params.dt`` > 0 from the discrete LQR (:func:`robolab_ros.control.lqr.dlqr`) on
    its discretisation at dt (:func:`discrete_error_model`). The feedforward is (10.13) with
    the LQR's heading gain: delta_ss(kappa, u) - K_3 beta_ss, which makes the steady lateral
    error on a constant-radius curve zero.

    Parameters
    ----------
    vehicle : VehicleParams
    params : LateralLQRParams
    """

    def __init__(self, vehicle, params=LateralLQRParams()):
        from robolab_ros.control.lqr import dlqr, lqr
        from robolab_ros.vehicle.bicycle import error_model_lpv

        self.vehicle, self.params = vehicle, params
        lpv = error_model_lpv(vehicle)
        Q = np.diag(np.asarray(params.q, dtype=float))
        R = np.array([[float(params.r)]])
        self.speeds = np.asarray(params.speeds, dtype=float)
        gains, cl = [], []
        for u in self.speeds:
            if params.dt > 0:        # (10.12) on the model sampled at the controller's rate
                Ad, Bd, _ = discrete_error_model(vehicle, u, params.dt)
                res = dlqr(Ad, Bd, Q, R)
            else:
                A, B1, _ = lpv.matrices(u)
                res = lqr(A, B1, Q, R)
            gains.append(np.asarray(res.K, dtype=float).reshape(4))
            cl.append(np.asarray(res.closed_loop_eigenvalues))
        self.gains = np.array(gains)
        self.closed_loop_eigenvalues = cl

    def reset(self):
        """No state to reset."""

    def gain(self, u):
        """K(u) (4,), linearly interpolated on the speed grid, held outside it."""
        sp = self.speeds
        if u <= sp[0]:
            return self.gains[0].copy()
        if u >= sp[-1]:
            return self.gains[-1].copy()
        i = int(np.searchsorted(sp, u)) - 1
        w = (u - sp[i]) / (sp[i + 1] - sp[i])
        return (1.0 - w) * self.gains[i] + w * self.gains[i + 1]

    def feedforward(self, kappa, u, K=None):
        """delta_ff (rad) = (L + K_us u^2 / g) kappa - K_3 beta_ss(kappa, u) (10.13)-(10.14)."""
        p = self.vehicle
        K = self.gain(u) if K is None else K
        beta_ss = (p.lr - p.m * p.lf * u * u / (p.L * p.c_alpha_r)) * kappa
        return curvature_feedforward(kappa, u, p.L, p.K_us, p.g) - K[2] * beta_ss

    def update(self, y_e, y_e_dot, psi_e, psi_e_dot, kappa, u, dt=0.0):
        """Steering command from the errors and their rates (m, m/s, rad, rad/s) (see
        :func:`error_rates`), the curvature kappa (1/m) and the speed u (m/s)."""
        check_finite_scalars(y_e=y_e, y_e_dot=y_e_dot, psi_e=psi_e, psi_e_dot=psi_e_dot,
                             kappa=kappa, u=u)
        K = self.gain(u)
        x = np.array([y_e, y_e_dot, wrap_angle(psi_e), psi_e_dot])
        # (10.11): delta_fb = -K x of (10.12), delta_ff of (10.13)
        return _command(-float(K @ x), self.feedforward(kappa, u, K), self.params.max_steer,
                        'lqr')


# ---------------------------------------------------------------------------------------------
# MPC on the error model, with steering and steering-rate limits
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class LateralMPCParams:
    """Weights, horizon and limits of the lateral MPC (:class:`LateralMPC`).

    Attributes
    ----------
    q : tuple of 4 floats
        Diagonal weights on the deviation of (y_e, y_e_dot, psi_e, psi_e_dot) from the
        steady state of the curve (1/m^2, s^2/m^2, 1/rad^2, s^2/rad^2).
    r : float
        Weight on the steering's deviation from its steady-state value (1/rad^2).
    r_rate : float
        Weight on the steering change per sample (1/rad^2), > 0.
    horizon : int
        Prediction horizon N in samples (>= 1); N dt seconds.
    dt : float
        Sample time (s): the controller's tick.
    max_steer : float
        Steering limit (rad), a hard constraint on every predicted steering angle.
    max_steer_rate : float
        Steering-rate limit (rad/s), a hard constraint on every predicted change
        (max_steer_rate dt per sample).
    speeds : tuple of floats
        Increasing speed grid (m/s, > 0): one prediction model and QP per speed, set up at
        configure time; each tick uses the grid speed nearest the measured one.
    """

    q: tuple = (4.0, 0.0, 1.0, 0.0)
    r: float = 1.0
    r_rate: float = 1.0
    horizon: int = 25
    dt: float = 0.02
    max_steer: float = 0.6
    max_steer_rate: float = 2.0
    speeds: tuple = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0)

    def __post_init__(self):
        LateralLQRParams(q=self.q, r=self.r, speeds=self.speeds, max_steer=self.max_steer)
        if isinstance(self.horizon, bool) or not isinstance(self.horizon, (int, np.integer)) \
                or self.horizon < 1:
            raise InputError(f'LateralMPCParams.horizon must be an integer >= 1 (samples); '
                             f'got {self.horizon!r}')
        _check_params(self, positive=('r_rate', 'dt', 'max_steer_rate'))


class LateralMPC:
    """Linear MPC on the error model (10.6)-(10.10) with steering and steering-rate limits.

    Prediction model: the error model sampled at dt (:func:`discrete_error_model`, the
    controller's rate), with the state augmented by the previous steering angle and the road's
    yaw rate, z = (y_e, y_e_dot, psi_e, psi_e_dot, delta_prev, psi_des_dot), and the steering
    change d_delta as the input:

        x+ = Ad x + Bd (delta_prev + d_delta) + Ed psi_des_dot,
        delta_prev+ = delta_prev + d_delta,   psi_des_dot+ = psi_des_dot.

    So |delta| <= max_steer is a bound on a state and |d_delta| <= max_steer_rate dt one on
    the input, both hard constraints of :class:`~robolab_ros.control.mpc.LinearMPC`; the road
    term stays in the model without an affine term. The curvature at the projection is held
    over the horizon (psi_des_dot = u_grid kappa). The cost weighs the deviation from the
    curve's steady state (x_ss, delta_ss) of :func:`error_model_steady_state` (so the steady
    lateral error on a constant curve is zero, as with the feedforward (10.13)) and the
    steering change; the terminal weight is the discrete LQR's Riccati solution of the
    (stabilisable) first five states, so that far from the limits the MPC is the
    infinite-horizon LQR of that cost. delta = delta_ss + delta_fb (10.11).

    Each tick is warm-started from the last solution shifted by one step (LinearMPC), unless
    ``warm_start`` is False (every solve cold, for comparison). A failed solve holds the
    steering (d_delta = 0) and counts in ``failures``.

    Parameters
    ----------
    vehicle : VehicleParams
    params : LateralMPCParams
    warm_start : bool
    """

    def __init__(self, vehicle, params=LateralMPCParams(), warm_start=True):
        from robolab_ros.control.lqr import dlqr
        from robolab_ros.control.mpc import LinearMPC
        from robolab_ros.vehicle.bicycle import error_model_lpv

        self.vehicle, self.params, self.warm_start = vehicle, params, warm_start
        self.speeds = np.asarray(params.speeds, dtype=float)
        lpv = error_model_lpv(vehicle)
        q = np.asarray(params.q, dtype=float)
        Qz = np.diag(np.r_[q, params.r, 0.0])
        Rz = np.array([[float(params.r_rate)]])
        step = params.max_steer_rate * params.dt
        inf = np.inf
        self._models, self._mpcs = [], []
        for u in self.speeds:
            Ad, Bd, Ed = discrete_error_model(vehicle, u, params.dt)
            Az = np.zeros((6, 6))
            Az[:4, :4], Az[:4, 4:5], Az[:4, 5:6] = Ad, Bd, Ed
            Az[4, 4] = Az[5, 5] = 1.0
            Bz = np.r_[Bd[:, 0], 1.0, 0.0].reshape(6, 1)
            P5 = dlqr(Az[:5, :5], Bz[:5], Qz[:5, :5], Rz).P
            Qf = np.zeros((6, 6))
            Qf[:5, :5] = P5
            self._models.append(lpv.matrices(u))
            self._mpcs.append(LinearMPC(
                Az, Bz, Qz, Rz, params.horizon, Qf=Qf,
                x_min=[-inf] * 4 + [-params.max_steer, -inf],
                x_max=[inf] * 4 + [params.max_steer, inf], u_min=[-step], u_max=[step]))
        self.reset()

    def reset(self):
        """Steering back to 0, every warm start forgotten."""
        for m in self._mpcs:
            m.reset()
        self._active = None
        self.delta_prev = 0.0
        self.failures = 0
        self.last_result = None

    def grid_index(self, u):
        """Index of the grid speed nearest u (m/s)."""
        return int(np.argmin(np.abs(self.speeds - u)))

    def steady_state(self, kappa, i):
        """(z_ref (6,), delta_ss) of the curve kappa (1/m) in the model of grid speed i."""
        w = self.speeds[i] * kappa
        x_ss, d_ss = error_model_steady_state(*self._models[i], w)
        return np.r_[x_ss, d_ss, w], d_ss

    def update(self, y_e, y_e_dot, psi_e, psi_e_dot, kappa, u, dt=0.0):
        """Steering command from the errors and their rates (m, m/s, rad, rad/s), the
        curvature kappa (1/m) and the speed u (m/s); the solve is in ``last_result``
        (:class:`~robolab_ros.control.mpc.MPCResult`)."""
        check_finite_scalars(y_e=y_e, y_e_dot=y_e_dot, psi_e=psi_e, psi_e_dot=psi_e_dot,
                             kappa=kappa, u=u)
        i = self.grid_index(u)
        mpc = self._mpcs[i]
        if i != self._active or not self.warm_start:
            mpc.reset()          # its last solution is not of this run's last tick
            self._active = i
        z_ref, d_ss = self.steady_state(kappa, i)
        z0 = np.array([y_e, y_e_dot, wrap_angle(psi_e), psi_e_dot, self.delta_prev, z_ref[5]])
        res = mpc.solve(z0, x_ref=z_ref)
        self.last_result = res
        if res.feasible:
            delta = self.delta_prev + float(res.u[0])
        else:
            self.failures += 1
            delta = self.delta_prev
        cmd = _command(delta - d_ss, d_ss, self.params.max_steer, 'mpc')
        self.delta_prev = cmd.delta
        return cmd

"""Discrete PID controller (2.4.2): parallel form (2.28), ideal form (2.29).

u = Kp e + Ki int e dt + Kd de/dt   (2.28),   H_c(s) = Kp (1 + 1/(tau_I s) + tau_D s)   (2.29)

with the practical additions every real loop needs: derivative on the measurement (no kick
on a set-point step), a first-order derivative filter Kd s / (tau_f s + 1), output limits,
anti-windup by clamping (conditional integration) or back-calculation, bumpless gain changes
and :meth:`PID.reset`. One object controls n joints elementwise when the gains or limits are
arrays of shape (n,).

Discretisation, per tick of length dt (s), error e = setpoint - measurement:

- P = Kp e;
- I: I_k = I_{k-1} + Ki e_k dt (backward rectangle), stored in output units so a change of
  Ki does not move the output;
- D: the filtered rate d_k of the derivative signal (-measurement, or e for
  :meth:`PID.update_error`) by backward Euler of s / (tau_f s + 1):
  d_k = (tau_f d_{k-1} + (v_k - v_{k-1})) / (tau_f + dt), D = Kd d_k; d = 0 on the first tick.
  Where the rate of the error is measured (``rate=``, e.g. qd_d - qd from a joint's encoder
  velocity) it is filtered instead of differencing e, by backward Euler of 1 / (tau_f s + 1):
  d_k = (tau_f d_{k-1} + dt rate_k) / (tau_f + dt), starting at d = rate;
- the output u = u_ff + P + I + D with an optional feed-forward u_ff, limited to
  [u_min, u_max]; anti-windup acts on the limited total, so a feed-forward that uses up the
  range stops the integrator as well.

Example
-------
>>> pid = PID(2.0, ki=1.0)
>>> pid.update(1.0, 0.0, 0.1)     # 2 * 1 + 1 * 1 * 0.1
2.1
"""

import math

import numpy as np

from robolab_ros.errors import DimensionError, InputError

ANTI_WINDUP = ('clamp', 'back_calculation', 'none')


def _param(name, value, allow_inf=False):
    arr = np.asarray(value, dtype=float)
    if arr.ndim > 1:
        raise DimensionError(f'{name} has shape {arr.shape}; expected a scalar or (n,)')
    bad = np.isnan(arr) if allow_inf else ~np.isfinite(arr)
    if np.any(bad):
        raise InputError(f'{name} must be {"a number" if allow_inf else "finite"}; '
                         f'got {arr.tolist()}')
    return arr.copy()


def _dt(dt):
    try:
        dt = float(dt)
    except (TypeError, ValueError):
        raise InputError(f'dt must be a number of seconds > 0; got {dt!r}') from None
    if not (math.isfinite(dt) and dt > 0):
        raise InputError(f'dt must be a finite number of seconds > 0; got {dt}')
    return dt


class PID:
    """PID controller, parallel form (2.28), with filter, limits and anti-windup.

    Parameters
    ----------
    kp : float or array (n,)
        Proportional gain, output units per error unit.
    ki : float or array (n,)
        Integral gain, output units per (error unit * s).
    kd : float or array (n,)
        Derivative gain, output units per (error unit / s).
    tau_f : float or array (n,)
        Time constant of the first-order derivative filter, s (0: no filter).
    u_min, u_max : float or array (n,)
        Output limits (output units); +-inf for none.
    anti_windup : {'clamp', 'back_calculation', 'none'}
        'clamp': the integrator stops while the output is saturated and the error would
        push it further into saturation (conditional integration). 'back_calculation': the
        integrator is driven back by k_aw (u_sat - u_unsat) (Astrom & Hagglund).
        'none': the integrator winds up.
    k_aw : float or array (n,), optional
        Back-calculation gain, 1/s. Default 1/T_t with T_t = sqrt(tau_I tau_D)
        (tau_I = Kp/Ki, tau_D = Kd/Kp), T_t = tau_I without derivative action, and 1/s where
        Kp = 0. The discrete correction per tick is capped at the full saturation excess
        (k_aw dt <= 1) so it cannot overshoot.
    derivative_on_measurement : bool
        :meth:`update` differentiates -measurement (no derivative kick on set-point steps);
        False differentiates the error.

    Notes
    -----
    The shape of the internal state is the broadcast shape of the parameters and the first
    inputs; later inputs must keep it. Scalar in, float out; arrays in, (n,) out.
    """

    def __init__(self, kp, ki=0.0, kd=0.0, *, tau_f=0.0, u_min=-math.inf, u_max=math.inf,
                 anti_windup='clamp', k_aw=None, derivative_on_measurement=True):
        self.anti_windup = anti_windup
        self.derivative_on_measurement = bool(derivative_on_measurement)
        self._kp = _param('kp', kp)
        self._ki = _param('ki', ki)
        self._kd = _param('kd', kd)
        self.tau_f = _param('tau_f', tau_f)
        if np.any(self.tau_f < 0):
            raise InputError(f'tau_f must be >= 0 s; got {self.tau_f.tolist()}')
        self.u_min = _param('u_min', u_min, allow_inf=True)
        self.u_max = _param('u_max', u_max, allow_inf=True)
        if np.any(self.u_min > self.u_max):
            raise InputError(f'u_min must be <= u_max; got u_min = {self.u_min.tolist()}, '
                             f'u_max = {self.u_max.tolist()}')
        self._k_aw_user = None if k_aw is None else _param('k_aw', k_aw)
        if self._k_aw_user is not None and np.any(self._k_aw_user < 0):
            raise InputError(f'k_aw must be >= 0 1/s; got {self._k_aw_user.tolist()}')
        try:
            self._shape = np.broadcast_shapes(*(a.shape for a in self._params()))
        except ValueError:
            shapes = {n: a.shape for n, a in zip(
                ('kp', 'ki', 'kd', 'tau_f', 'u_min', 'u_max', 'k_aw'), self._params())}
            raise DimensionError(f'gains and limits must be scalars or share one shape (n,); '
                                 f'got {shapes}') from None
        self._update_k_aw()
        self._flags()
        self.reset()

    @property
    def anti_windup(self):
        """'clamp', 'back_calculation' or 'none'; may be changed between ticks."""
        return self._anti_windup

    @anti_windup.setter
    def anti_windup(self, mode):
        if mode not in ANTI_WINDUP:
            raise InputError(f'anti_windup = {mode!r}; expected one of {ANTI_WINDUP}')
        self._anti_windup = mode

    def set_filter(self, tau_f):
        """New derivative-filter time constant tau_f (s, >= 0, scalar or (n,)) between ticks.

        The filter state d is kept, so the D term Kd d does not jump; only its dynamics from
        the next tick on change.
        """
        tau_f = _param('tau_f', tau_f)
        if np.any(tau_f < 0):
            raise InputError(f'tau_f must be >= 0 s; got {tau_f.tolist()}')
        try:
            np.broadcast_shapes(self._shape, tau_f.shape)
        except ValueError:
            raise DimensionError(f'tau_f has shape {tau_f.shape}; expected a scalar or '
                                 f'{self._shape}') from None
        self.tau_f = tau_f
        self._dt_cached = None
        self._flags()

    def _flags(self):
        # terms that are zero for every element are skipped on the tick (adding 0 is a no-op)
        self._i_on = self._ki != 0
        self._has_i = bool(np.any(self._i_on))
        self._ki_dt_for = None                  # dt of the cached Ki dt
        self._has_d = bool(np.any(self._kd != 0))
        self._filtered = bool(np.any(self.tau_f != 0))

    def _params(self):
        out = [self._kp, self._ki, self._kd, self.tau_f, self.u_min, self.u_max]
        if self._k_aw_user is not None:
            out.append(self._k_aw_user)
        return out

    def _update_k_aw(self):
        if self._k_aw_user is not None:
            self.k_aw = self._k_aw_user
            return
        kp, ki, kd = np.broadcast_arrays(self._kp, self._ki, self._kd)
        with np.errstate(divide='ignore', invalid='ignore'):
            tau_i = np.where(ki != 0, kp / np.where(ki != 0, ki, 1.0), np.inf)
            tau_d = np.where(kp != 0, kd / np.where(kp != 0, kp, 1.0), 0.0)
            t_t = np.where(tau_d > 0, np.sqrt(tau_i * tau_d), tau_i)
            k_aw = np.where((kp != 0) & np.isfinite(t_t) & (t_t > 0), 1.0 / t_t, 1.0)
        self.k_aw = k_aw

    @classmethod
    def from_ideal(cls, kp, tau_i, tau_d=0.0, **kw):
        """PID from the ideal form Kp (1 + 1/(tau_I s) + tau_D s) (2.29).

        Ki = Kp / tau_I (tau_I = inf: no integral action), Kd = Kp tau_D; tau_I > 0 s,
        tau_D >= 0 s. Other keyword arguments go to :class:`PID`.
        """
        kp = _param('kp', kp)
        tau_i = _param('tau_i', tau_i, allow_inf=True)
        tau_d = _param('tau_d', tau_d)
        if np.any(tau_i <= 0):
            raise InputError(f'tau_i must be > 0 s (inf for no integral); got {tau_i.tolist()}')
        if np.any(tau_d < 0):
            raise InputError(f'tau_d must be >= 0 s; got {tau_d.tolist()}')
        ki = np.where(np.isinf(tau_i), 0.0, kp / tau_i)
        return cls(kp, ki, kp * tau_d, **kw)

    # -- gains ------------------------------------------------------------------------------

    @property
    def kp(self):
        """Proportional gain (2.28)."""
        return self._kp

    @property
    def ki(self):
        """Integral gain (2.28), 1/s times Kp's units."""
        return self._ki

    @property
    def kd(self):
        """Derivative gain (2.28), s times Kp's units."""
        return self._kd

    def set_gains(self, kp=None, ki=None, kd=None, bumpless=True):
        """Change gains between ticks; None keeps a gain.

        Bumpless (default): the integral term absorbs the change of the P and D terms at the
        last tick's error and rate, I += (Kp_old - Kp_new) e + (Kd_old - Kd_new) d, so the
        output does not jump; the stored integral is in output units, so a change of Ki
        alone moves nothing. Where the new Ki is 0 there is no integrator to absorb the
        change and the output jumps (an integral offset that never decays would be worse).
        """
        new = {}
        for name, value, old in (('kp', kp, self._kp), ('ki', ki, self._ki),
                                 ('kd', kd, self._kd)):
            arr = old if value is None else _param(name, value)
            new[name] = arr
        try:
            np.broadcast_shapes(self._shape, *(a.shape for a in new.values()))
        except ValueError:
            raise DimensionError(f'new gains must broadcast to shape {self._shape}; got '
                                 f'{ {k: v.shape for k, v in new.items()} }') from None
        if bumpless and self._e_last is not None:
            delta = (self._kp - new['kp']) * self._e_last + (self._kd - new['kd']) * self._d
            self._i = self._i + np.where(new['ki'] != 0, delta, 0.0)
        self._kp, self._ki, self._kd = new['kp'], new['ki'], new['kd']
        self._update_k_aw()
        self._flags()

    # -- state --------------------------------------------------------------------------------

    def reset(self):
        """Forget the integral, the derivative history and the last output."""
        self._i = np.zeros(self._shape)
        self._d = np.zeros(self._shape)
        self._v_last = None          # last derivative signal
        self._d_mode = None          # 'measurement' or 'error'
        self._e_last = None
        self._state_shape = None
        self._dt_cached = None
        self.u_last = None

    @property
    def integral(self):
        """The integral term I (output units)."""
        return self._i.copy()

    def update(self, setpoint, measurement, dt):
        """One tick with e = setpoint - measurement; derivative on the measurement unless
        ``derivative_on_measurement`` is False (2.28).

        Parameters
        ----------
        setpoint, measurement : float or array (n,)
            Reference and measured value, in the units of the controlled variable.
        dt : float
            Tick length, s (> 0, finite).

        Returns
        -------
        float or ndarray (n,)
            The command u, limited to [u_min, u_max].
        """
        dt = _dt(dt)
        sp = self._input('setpoint', setpoint)
        ym = self._input('measurement', measurement)
        e = sp - ym
        if self.derivative_on_measurement:
            return self._step(e, -ym, 'measurement', dt)
        return self._step(e, e, 'error', dt)

    def update_error(self, error, dt, rate=None, feedforward=None, integrate=None):
        """One tick from the error e directly (2.28); the derivative acts on e, or on ``rate``.

        Parameters
        ----------
        error : float or array (n,)
            e = setpoint - measurement.
        dt : float
            Tick length, s (> 0, finite).
        rate : float or array (n,), optional
            The measured rate of the error, de/dt (e.g. qd_d - qd); the D term is then
            Kd rate / (tau_f s + 1) instead of Kd s e / (tau_f s + 1) by differencing.
        feedforward : float or array (n,), optional
            u_ff added before the limits: u = sat(u_ff + P + I + D).
        integrate : bool array (n,), optional
            Where False the integrator holds this tick (conditional integration).

        Returns
        -------
        float or ndarray (n,)
            The command u, limited to [u_min, u_max].
        """
        dt = _dt(dt)
        e = np.array(self._input('error', error))     # a copy: it is kept as history
        if rate is None:
            if feedforward is None and integrate is None:
                return self._step(e, e, 'error', dt)
            v, mode = e, 'error'
        else:
            v, mode = np.array(self._input('rate', rate)), 'rate'
        ff = None if feedforward is None else self._input('feedforward', feedforward)
        mask = None
        if integrate is not None:
            mask = np.asarray(integrate)
            if mask.dtype != bool or (mask.ndim and mask.shape != self._state_shape):
                raise DimensionError(f'integrate must be booleans of shape '
                                     f'{self._state_shape}; got {mask.dtype} {mask.shape}')
        return self._step(e, v, mode, dt, ff, mask)

    def step(self, error, rate, dt, feedforward=None, integrate=None):
        """:meth:`update_error` with ``rate`` for a caller that has checked its inputs: the
        per-tick fast path of a real-time loop (no checks, no copies).

        ``error``, ``rate`` and ``feedforward`` are finite float arrays of one shape (n,)
        (the shape of the gains where they are arrays) that the caller does not modify
        afterwards; ``dt`` a float > 0 s; ``integrate`` None or a bool array (n,).
        """
        if self._state_shape is None:
            self._input('error', error)                  # fixes the state's shape once
        return self._step(error, rate, 'rate', dt, feedforward, integrate)

    def _input(self, name, value):
        arr = np.asarray(value, dtype=float)
        if not np.isfinite(arr).all():
            raise InputError(f'{name} must be finite; got {arr.tolist()}')
        shape = self._state_shape
        if shape is not None and (arr.shape == shape or arr.ndim == 0):
            return arr                                   # the per-tick fast path
        if shape is None:
            try:
                shape = np.broadcast_shapes(self._shape, arr.shape)
            except ValueError:
                raise DimensionError(f'{name} has shape {arr.shape}; expected a scalar or '
                                     f'{self._shape} (the gains)') from None
            if len(shape) > 1:
                raise DimensionError(f'{name} has shape {arr.shape}; expected a scalar or (n,)')
            self._state_shape = shape
            self._i = np.broadcast_to(self._i, shape).copy()
            self._d = np.broadcast_to(self._d, shape).copy()
            return arr
        try:
            ok = np.broadcast_shapes(arr.shape, shape) == shape
        except ValueError:
            ok = False
        if not ok:
            raise DimensionError(f'{name} has shape {arr.shape}; expected {shape} as on the '
                                 'previous ticks')
        return arr

    def _step(self, e, v, mode, dt, ff=None, mask=None):
        shape = self._state_shape
        if e.shape != shape:
            e = np.broadcast_to(e, shape)
        if v.shape != shape:
            v = np.broadcast_to(v, shape)
        if dt != self._dt_cached:                # backward-Euler filter coefficients
            self._dt_cached = dt
            self._f_a = self.tau_f / (self.tau_f + dt)
            self._f_b = 1.0 / (self.tau_f + dt)
            self._f_r = dt * self._f_b          # 1 - f_a, the weight of a measured rate
        if mode == 'rate':
            # D of a measured rate (2.28): d = rate / (tau_f s + 1), backward Euler
            if not self._filtered or self._v_last is None or self._d_mode != mode:
                d = v
            else:
                d = self._f_a * self._d + self._f_r * v
        elif self._v_last is None or self._d_mode != mode:
            d = np.zeros(shape)
        else:
            # D of the differenced signal (2.28): Kd s / (tau_f s + 1), backward Euler
            d = self._f_a * self._d + self._f_b * (v - self._v_last)
        pd = self._kp * e
        if self._has_d:
            pd = pd + self._kd * d
        if ff is not None:
            pd = pd + ff                             # u_ff + P + D
        if self._has_i:
            if self._ki_dt_for != dt:
                self._ki_dt, self._ki_dt_for = self._ki * dt, dt
            ki_e_dt = self._ki_dt * e if mask is None else self._ki_dt * e * mask
            i_cand = self._i + ki_e_dt               # the I of (2.28), backward rectangle
        else:
            ki_e_dt = None
            i_cand = self._i
        v_unsat = pd + i_cand
        u = np.minimum(np.maximum(v_unsat, self.u_min), self.u_max)
        i_new = i_cand
        if ki_e_dt is not None and self._anti_windup != 'none':
            excess = v_unsat - u                     # > 0 above u_max, < 0 below u_min
            if np.count_nonzero(excess):             # (ndarray.any costs 4x more)
                if self._anti_windup == 'clamp':
                    # hold the integrator where the error pushes further into saturation
                    hold = ki_e_dt * excess > 0
                    i_new = np.where(hold, self._i, i_cand)
                    u = np.minimum(np.maximum(pd + i_new, self.u_min), self.u_max)
                else:                                # back-calculation, where Ki != 0
                    i_new = i_cand - np.minimum(self.k_aw * dt, 1.0) * excess * self._i_on
        self._i = i_new
        self._d = d
        self._v_last = v
        self._d_mode = mode
        self._e_last = e
        out = float(u) if u.ndim == 0 else u
        self.u_last = out
        return out

    # -- analysis -----------------------------------------------------------------------------

    def transfer_function(self):
        """The continuous controller C(s) = Kp + Ki/s + Kd s/(tau_f s + 1) (2.28) (scalar gains).

        Linear part only (no limits). With Ki = 0 the s in the denominator is cancelled.
        """
        from robolab_ros.control.lti import TransferFunction

        vals = [self._kp, self._ki, self._kd, self.tau_f]
        if any(a.ndim for a in vals):
            raise DimensionError('transfer_function needs scalar gains; this PID has arrays of '
                                 f'shape {self._shape}')
        kp, ki, kd, tf = (float(a) for a in vals)
        # over the common denominator s (tau_f s + 1)
        num = [kp * tf + kd, kp + ki * tf, ki]
        den = [tf, 1.0, 0.0]
        if ki == 0:
            num, den = num[:2], den[:2]
        return TransferFunction(num, den)

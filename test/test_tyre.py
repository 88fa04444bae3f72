"""Tyre force laws (§9.5.3, §9.7): linear (9.40)-(9.41) and the saturating brush tyre.

References: the brush model integrated numerically over the contact patch (scipy quad), the
friction limit mu F_z, the cornering stiffness as the slope at zero slip, statics of the
axle loads.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from robolab_ros.errors import InputError
from robolab_ros.vehicle.bicycle import PASSENGER_CAR, RACECAR
from robolab_ros.vehicle.tyre import BrushTyre, LinearTyre, brush_tyres, static_axle_loads

TYRE = BrushTyre(c_alpha=80e3, mu=0.9, f_z=7900.0)


def brush_integral(tyre, alpha, a=0.1):
    """The brush model over a contact patch of half-length a (m), integrated numerically.

    Parabolic pressure q(x) = 3 F_z / (4 a) (1 - x^2 / a^2) on x in [-a, a] (leading edge at
    +a); a bristle entering at the leading edge deflects (a - x) tan(alpha) while it adheres,
    with stiffness c_p per unit length (C_alpha = 2 c_p a^2), and slides where its force
    would exceed mu q(x): the force per length is min(c_p (a - x) |tan alpha|, mu q(x)).
    """
    c_p = tyre.c_alpha / (2 * a * a)
    t = abs(math.tan(alpha))

    def per_length(x):
        return min(c_p * (a - x) * t, tyre.mu * 3 * tyre.f_z / (4 * a) * (1 - (x / a) ** 2))

    # where the bristles start to slide (a hint for the quadrature, not part of the answer)
    x_s = 4 * a ** 3 * c_p * t / (3 * tyre.mu * tyre.f_z) - a
    points = [x_s] if -a < x_s < a else None
    value, _ = quad(per_length, -a, a, epsabs=1e-10, epsrel=1e-12, limit=200, points=points)
    return math.copysign(value, alpha)


def test_brush_tyre_is_the_integrated_brush_model():
    for alpha in np.concatenate([np.linspace(-0.6, 0.6, 41), [1e-4, -3e-3, 0.2608, 1.2]]):
        assert TYRE.force(alpha) == pytest.approx(brush_integral(TYRE, alpha), rel=1e-8,
                                                  abs=1e-6)


def test_brush_tyre_is_linear_at_small_slip_and_bounded_by_mu_fz():
    lin = LinearTyre(TYRE.c_alpha)
    h = 1e-7
    assert (TYRE.force(h) - TYRE.force(-h)) / (2 * h) == pytest.approx(TYRE.c_alpha, rel=1e-6)
    # the first deviation from (9.40): F / (C alpha) = 1 - C |alpha| / (3 mu F_z) + O(alpha^2)
    for alpha in (1e-5, 1e-4, 1e-3):
        dev = 1 - TYRE.force(alpha) / lin.force(alpha)
        assert dev == pytest.approx(TYRE.c_alpha * alpha / (3 * TYRE.mu * TYRE.f_z), rel=1e-2)
    alpha = np.linspace(-1.5, 1.5, 20001)
    F = TYRE.force(alpha)
    assert np.all(np.abs(F) <= TYRE.mu * TYRE.f_z * (1 + 1e-12))
    assert np.all(np.diff(F) >= -1e-9)                               # monotonic
    beyond = np.abs(alpha) >= TYRE.saturation_angle
    np.testing.assert_allclose(np.abs(F[beyond]), TYRE.mu * TYRE.f_z, rtol=1e-12)
    # smooth where the patch starts to slide: the slope falls to zero from below
    a_sl = TYRE.saturation_angle
    assert TYRE.force(a_sl * (1 - 1e-6)) == pytest.approx(TYRE.mu * TYRE.f_z, rel=1e-10)
    slope = (TYRE.force(a_sl * (1 - 1e-4)) - TYRE.force(a_sl * (1 - 2e-4))) / (1e-4 * a_sl)
    assert abs(slope) < 1e-4 * TYRE.c_alpha
    assert lin.force(0.5) > TYRE.mu * TYRE.f_z * 4                   # (9.40) has no limit


def test_axle_loads_are_the_statics_of_the_vehicle():
    for p in (PASSENGER_CAR, RACECAR):
        fzf, fzr = static_axle_loads(p)
        assert fzf + fzr == pytest.approx(p.m * p.g, rel=1e-14)         # vertical balance
        assert fzf * p.lf == pytest.approx(fzr * p.lr, rel=1e-14)       # moments about the CoG
        front, rear = brush_tyres(p, 0.7)
        assert (front.c_alpha, rear.c_alpha, front.f_z, rear.f_z) == (p.c_alpha_f, p.c_alpha_r,
                                                                      fzf, fzr)
        assert front.mu == rear.mu == 0.7


def test_tyre_inputs_are_checked():
    with pytest.raises(InputError, match=r'BrushTyre.mu \(-\) must be > 0; got 0.0'):
        BrushTyre(80e3, 0.0, 5000.0)
    with pytest.raises(InputError, match='BrushTyre.f_z'):
        BrushTyre(80e3, 0.9, -1.0)
    with pytest.raises(InputError, match='LinearTyre.c_alpha'):
        LinearTyre(math.nan)
    with pytest.raises(InputError, match=r'alpha \(rad\) must lie in'):
        TYRE.force(2.0)
    assert isinstance(TYRE.force(0.1), float) and TYRE.force(np.zeros(3)).shape == (3,)

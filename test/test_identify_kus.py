"""K_us from circle runs (9.53): the fit against synthetic closed-form runs, and the
racecar preset's value against the PyBullet plant (tools/identify_kus.py)."""

import importlib.util
import math
import os

import numpy as np
import pytest

from robolab_ros.errors import InputError
from robolab_ros.vehicle.bicycle import (G, PASSENGER_CAR, RACECAR, RACECAR_K_US,
                                         VehicleParams, fit_understeer_gradient,
                                         front_stiffness_for_understeer)

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_fit_recovers_k_us_of_closed_form_runs_and_reports_the_residual():
    L, K = 0.325, 0.045
    R = np.array([7.0, 3.5, 2.2, 7.0, 3.5, 2.2])
    u = np.array([1.0, 1.0, 1.0, 2.0, 2.0, 2.0])
    ay_g = u ** 2 / R / G
    exact = fit_understeer_gradient(np.arctan(L / R) + K * ay_g, R, u, L,
                                    exact_kinematic=True)
    assert exact.K_us == pytest.approx(K, rel=1e-12) and exact.residual_rms < 1e-15
    small = fit_understeer_gradient(L / R + K * ay_g, R, u, L)
    assert small.K_us == pytest.approx(K, rel=1e-12) and small.n == 6
    # noise e on the runs: least squares K + sum(x e) / sum(x^2), residual e minus its fit
    e = np.array([1e-3, -2e-3, 0.5e-3, 0.0, 1.5e-3, -1e-3])
    noisy = fit_understeer_gradient(L / R + K * ay_g + e, R, u, L)
    assert noisy.K_us == pytest.approx(K + ay_g @ e / (ay_g @ ay_g), rel=1e-12)
    res = e - (ay_g @ e / (ay_g @ ay_g)) * ay_g
    assert noisy.residual_rms == pytest.approx(math.sqrt(np.mean(res ** 2)), rel=1e-12)
    assert noisy.residual_max == pytest.approx(np.abs(res).max(), rel=1e-12)
    assert noisy.K_us_std == pytest.approx(math.sqrt(res @ res / 5 / (ay_g @ ay_g)), rel=1e-12)
    with pytest.raises(InputError, match='non-zero'):
        fit_understeer_gradient([0.1], [0.0], [1.0], L)


def test_front_stiffness_gives_the_asked_k_us():
    for k in (-0.01, 0.0, 0.02, 0.1):
        cf = front_stiffness_for_understeer(PASSENGER_CAR, k)
        p = VehicleParams(m=1500.0, Iz=2500.0, lf=1.2, lr=1.4, c_alpha_f=cf, c_alpha_r=100e3)
        assert p.m * p.g / p.L * (p.lr / cf - p.lf / p.c_alpha_r) == pytest.approx(k, abs=1e-15)
    with pytest.raises(InputError, match='C_alpha_f'):
        front_stiffness_for_understeer(PASSENGER_CAR, -1.0)


@pytest.mark.graph
def test_the_racecar_preset_is_what_the_plant_circles_give(capsys):
    """tools/identify_kus.py on the PyBullet plant (about 20 runs): the preset's K_us is its
    fit, within the fit's standard error."""
    spec = importlib.util.spec_from_file_location(
        'identify_kus', os.path.join(ROOT, 'tools', 'identify_kus.py'))
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    assert tool.main([]) == 0
    out = capsys.readouterr().out
    print(out)
    line = next(x for x in out.splitlines() if x.startswith('K_us = '))
    k, std = float(line.split()[2]), float(line.split('standard error ')[1].split(')')[0])
    assert abs(k - RACECAR_K_US) < std and abs(RACECAR.K_us - RACECAR_K_US) < 1e-12

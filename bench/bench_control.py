"""Benchmarks of the LTI control toolkit: PID update, LQR solve, MPC solve (microseconds).

The LQR and MPC plant is the cart-pole linearised about the upright (4 states, 1 input):
cart 1 kg, pole 0.1 kg, half-length 0.5 m; MPC at dt = 0.05 s with |u| <= 3 N, |x| <= 1 m,
|theta| <= 0.5 rad, run in closed loop (each solve warm-started from the previous one) with a
velocity kick every 100 solves so the bounds become active now and then.
"""

import numpy as np

from bench.common import Table, time_us
from robolab_ros.control import lti
from robolab_ros.control.lqr import dlqr, lqr
from robolab_ros.control.mpc import LinearMPC
from robolab_ros.control.pid import PID


def cart_pole(M=1.0, m=0.1, l=0.5, g=9.81):
    """(A, B) of the cart-pole linearised upright; x = (p, p_dot, theta, theta_dot)."""
    A = np.array([[0.0, 1.0, 0.0, 0.0],
                  [0.0, 0.0, -m * g / M, 0.0],
                  [0.0, 0.0, 0.0, 1.0],
                  [0.0, 0.0, (M + m) * g / (M * l), 0.0]])
    B = np.array([[0.0], [1.0 / M], [0.0], [-1.0 / (M * l)]])
    return A, B


def _pid_rows():
    rows = []
    n = 7
    pid = PID(np.full(n, 50.0), np.full(n, 5.0), np.full(n, 2.0), tau_f=0.002,
              u_min=np.full(n, -80.0), u_max=np.full(n, 80.0), anti_windup='clamp')
    sp = np.linspace(-1, 1, n)
    state = {'q': np.zeros(n)}

    def tick():
        u = pid.update(sp, state['q'], 0.001)
        state['q'] = state['q'] + 1e-5 * u

    med, p99 = time_us(tick, 5000)
    rows.append(['PID.update, 7 joints (arrays, filter, clamp)', med, p99, ''])
    one = PID(50.0, 5.0, 2.0, tau_f=0.002, u_min=-80.0, u_max=80.0)
    med, p99 = time_us(lambda: one.update(1.0, 0.2, 0.001), 5000)
    rows.append(['PID.update, 1 joint (scalars)', med, p99, ''])
    return rows


def _lqr_rows():
    A, B = cart_pole()
    Q, R = np.diag([10.0, 1.0, 10.0, 1.0]), np.array([[0.1]])
    rows = []
    med, p99 = time_us(lambda: lqr(A, B, Q, R), 300, warmup=10)
    rows.append(['lqr (CARE + checks), 4 states', med, p99, 'PBH, weights, residual'])
    from scipy.linalg import solve_continuous_are
    med, p99 = time_us(lambda: solve_continuous_are(A, B, Q, R), 300, warmup=10)
    rows.append(['  scipy solve_continuous_are alone', med, p99, 'reference'])
    Ad, Bd = lti.StateSpace(A, B).discretize(0.05)
    med, p99 = time_us(lambda: dlqr(Ad, Bd, Q, R), 300, warmup=10)
    rows.append(['dlqr (DARE + checks), 4 states', med, p99, ''])
    return rows


def _mpc_row(label, settings, repeat=2000):
    A, B = cart_pole()
    Ad, Bd = lti.StateSpace(A, B).discretize(0.05)
    Q, R = np.diag([10.0, 1.0, 10.0, 1.0]), np.array([[0.1]])
    mpc = LinearMPC(Ad, Bd, Q, R, 20, x_min=[-1.0, -2.0, -0.5, -5.0],
                    x_max=[1.0, 2.0, 0.5, 5.0], u_min=[-3.0], u_max=[3.0],
                    osqp_settings=settings)
    state = {'x': np.array([0.3, 0.0, 0.05, 0.0]), 'k': 0, 'iters': [], 'bad': 0}

    def step():
        res = mpc.solve(state['x'])
        state['iters'].append(res.iterations)
        state['bad'] += not res.feasible
        x = Ad @ state['x'] + Bd @ res.u
        state['k'] += 1
        if state['k'] % 100 == 0:
            x = x + np.array([0.0, 0.4, 0.0, 0.4])
        state['x'] = x

    med, p99 = time_us(step, repeat, warmup=50)
    note = (f'mean {np.mean(state["iters"]):.1f} ADMM iterations'
            f'{", %d infeasible" % state["bad"] if state["bad"] else ""}')
    return [label, med, p99, note]


def run():
    rows = _pid_rows() + _lqr_rows()
    rows.append(_mpc_row('LinearMPC.solve Np=20, 4 states, 1 input (defaults)', None))
    rows.append(_mpc_row('  same, eps 1e-3 and no polishing',
                         dict(eps_abs=1e-3, eps_rel=1e-3, polishing=False)))
    return [Table('Control toolkit (L2): PID, LQR, MPC', ['operation', 'median µs', 'p99 µs',
                                                          'notes'], rows)]

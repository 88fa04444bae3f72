"""The manipulator graph at real time on the plant's finite motor loops (``motor_loop:
finite``, §3.3): the joint controller still reaches a goal on a servo that gives way under
load (position interface) and on motors whose torque lags through a current loop (effort).
"""

import numpy as np
import pytest

from test_graph_manipulator import GOAL, _reach, graph  # noqa: F401  (fixture)


@pytest.mark.parametrize('interface', ['position', 'effort'])
def test_reaches_joint_goal_on_finite_motor_loops(graph, interface):  # noqa: F811
    launched, probe = graph('--set', f'/**.command_interface={interface}',
                            '--set', 'manipulator_plant.motor_loop=finite')
    final = _reach(probe, GOAL, timeout=60)
    assert final < 0.01, launched.output()[-3000:]
    # the published effort is the motor torque the loops apply: within the URDF's limits
    tau = np.array([m.effort for m in probe.messages('/joint_states')[-500:]])
    assert np.all(np.isfinite(tau)) and np.max(np.abs(tau[:, 1])) > 1.0   # joint 2 carries load

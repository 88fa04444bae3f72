"""The safety envelope at the real-time PyBullet plant (issue 19 item 2), over DDS: whatever
is published on the command topics, the arm stays inside the URDF's limits.

Three plants run at once, one per command interface, each on its own domain. Position:
NaN, a 1 rad jump (refused: the arm does not move) and joint 1 led on 0.3 rad past
its limit (clipped: the arm stops at it). Velocity: 10x the velocity limit on every joint.
Effort: 10x the effort limit on joint 1 with the others unpowered (the arm falls under
gravity). The limits are read from the URDF here, independently of the plant.
"""

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from robolab_ros.driver_check import urdf_joints
from robolab_ros.launch.harness import Monitor, graph_env
from robolab_ros.robots import IIWA_JOINTS, iiwa_urdf_path
from support import reserve_domain_id, start, stop, wait_for

LIMITS = urdf_joints(iiwa_urdf_path())
LOWER = np.array([LIMITS[j].lower for j in IIWA_JOINTS])
UPPER = np.array([LIMITS[j].upper for j in IIWA_JOINTS])
VMAX = np.array([LIMITS[j].velocity for j in IIWA_JOINTS])
EMAX = np.array([LIMITS[j].effort for j in IIWA_JOINTS])
TOPICS = {i: f'/forward_{i}_controller/commands' for i in ('position', 'velocity', 'effort')}
# a servo at a limit reads a little past it (check-driver's LIMIT_MARGIN_RAD)
MARGIN = 1e-3
# effort: joint 1 driven at 10x its limit and six unpowered links falling onto theirs, stopped
# by the plant's brake alone; the fresh-clone CI of 2026-12-18 (load ~3) read 1.4 mrad past a
# limit once, where it had passed within 1 mrad before. A broken envelope goes tenths of a
# radian past.
EFFORT_MARGIN = 2e-3


def beyond(q):
    """How far (rad) the worst joint of the states ``q`` (N, 7) went past its limits."""
    return float(np.max(np.maximum(q - UPPER, LOWER - q)))


def states(probe):
    msgs = probe.messages('/joint_states')
    return (np.array([m.position for m in msgs]), np.array([m.velocity for m in msgs]))


def publish_for(pub, data, seconds, rate=100.0):
    data = data if callable(data) else (lambda k, d=list(data): d)
    for k in range(int(seconds * rate)):
        pub.publish(Float64MultiArray(data=[float(x) for x in data(k)]))
        time.sleep(1.0 / rate)


def diag_value(probe, key):
    values = [int(float(kv.value)) for m in probe.messages('/diagnostics') for s in m.status
              if s.name == 'manipulator_plant' for kv in s.values if kv.key == key]
    return max(values, default=0)


def test_the_arm_stays_inside_its_limits_whatever_is_commanded():
    plants, probes = {}, {}
    try:
        for interface in TOPICS:
            d = reserve_domain_id()
            probes[interface] = probe = Monitor(d)
            probe.record(JointState, '/joint_states')
            probe.record(DiagnosticArray, '/diagnostics')
            plants[interface] = start(['python', '-m', 'sim_nodes.manipulator_plant',
                                       '--ros-args', '-p', f'command_interface:={interface}'],
                                      graph_env(d))
        pubs = {}
        for interface, probe in probes.items():
            assert wait_for(lambda: len(probe.messages('/joint_states')) > 10, 60), interface
            pubs[interface] = pub = probe.publisher(Float64MultiArray, TOPICS[interface])
            assert probe.wait_subscribers(pub)

        # -- position: NaN and a 1 rad jump change nothing ---------------------------------
        probe, pub = probes['position'], pubs['position']
        q0 = states(probe)[0][-1]
        probe.clear('/joint_states')
        publish_for(pub, [float('nan')] * 7, 0.3)
        publish_for(pub, q0 + np.array([1.0, 0, 0, 0, 0, 0, 0]), 0.6)   # 1 rad on joint 1
        q, _ = states(probe)
        assert len(q) > 100 and np.max(np.abs(q - q0)) < 1e-3, np.max(np.abs(q - q0))

        # -- position: joint 1 led 0.01 rad ahead of where it is (about 1 rad/s, the
        # trajectory generator's speed) on past its limit ------------------------------------
        def ahead(k):
            c = q0.copy()
            c[0] = min(states(probe)[0][-1, 0] + 0.01, UPPER[0] + 0.3)
            return c
        probe.clear('/joint_states')
        publish_for(pub, [float('nan')] * 7, 0.05)     # the first state of this phase
        wait_for(lambda: len(probe.messages('/joint_states')) > 0, 5)
        publish_for(pub, ahead, 0.2)
        assert wait_for(lambda: states(probe)[0][-1, 0] > UPPER[0] - 0.1 or
                        publish_for(pub, ahead, 0.1), 30)
        publish_for(pub, ahead, 0.5)                   # pushing on at the limit
        q, _ = states(probe)
        assert q[-1, 0] > UPPER[0] - 5e-3, q[-1]                  # it went to the limit
        assert beyond(q) < MARGIN, beyond(q)                     # and no further

        # -- velocity: 10x the limit on every joint, alternating signs ---------------------
        sign = np.array([1, -1, 1, -1, 1, -1, 1])
        publish_for(pubs['velocity'], 10.0 * VMAX * sign, 1.5)
        # -- effort: 10x the limit on joint 1, the other joints unpowered -------------------
        publish_for(pubs['effort'], [-10.0 * EMAX[0]] + [0.0] * 6, 1.5)
        for interface in ('velocity', 'effort'):
            q, v = states(probes[interface])
            assert len(q) > 500, interface
            margin = EFFORT_MARGIN if interface == 'effort' else MARGIN
            assert beyond(q) < margin, (interface, beyond(q))
            assert np.max(np.abs(v) - VMAX) < 0.5, (interface, np.max(np.abs(v), axis=0))
        q, _ = states(probes['velocity'])
        near = np.minimum(UPPER - q[-1], q[-1] - LOWER)
        assert np.all(near < 0.05), near           # every joint was driven onto a limit

        # -- /diagnostics counts what was refused and clipped --------------------------------
        def counted():
            return (diag_value(probes['position'], 'refused commands (position step)') > 0
                    and diag_value(probes['position'], 'clipped commands (beyond limits)') > 0
                    and diag_value(probes['velocity'], 'clipped commands (beyond limits)') > 0
                    and diag_value(probes['effort'], 'clipped commands (beyond limits)') > 0)
        assert wait_for(counted, 10)
        for interface, plant in plants.items():
            assert plant.poll() is None, interface
    finally:
        outs = {i: stop(p)[1] for i, p in plants.items()}
        for probe in probes.values():
            probe.close()
    out = outs['position']
    assert 'dropped command: non-finite' in out, out
    assert 'refused command (holding the last valid one): position command of ' \
           'lbr_iiwa_joint_1' in out and 'max_position_step 0.5 rad' in out, out
    assert 'position command of lbr_iiwa_joint_1 = ' in out and \
           f'rad clipped to its upper limit {UPPER[0]:.6g} rad' in out, out
    assert 'velocity command of lbr_iiwa_joint_1 = 100 rad/s clipped to its upper limit 10 ' \
           'rad/s (and 6 more joints)' in outs['velocity'], outs['velocity']
    assert 'effort command of lbr_iiwa_joint_1 = -3000 N m clipped to its lower limit -300 N m' \
           in outs['effort'], outs['effort']

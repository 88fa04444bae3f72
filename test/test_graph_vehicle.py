"""The vehicle and diff-drive graphs over real DDS (L9, L10).

Each test runs on its own ROS domain (localhost discovery only), starts the graph with the
project's launcher, talks to it from an in-test rclpy participant and stops every process it
started by process group.

The tracking runs start the graph with no preset (``vehicle_planner.scenario=none``) and send
the route once the in-test participant has discovered the graph: DDS discovery of a late
participant takes up to seconds here, and the vehicle would otherwise be half-way through
the course before the test hears its first ``/odom``. The route is the preset sampled every
0.25 m; the planner's spline through it reproduces the preset to a few millimetres (checked).
Lateral errors are measured independently of the controller: the CoG (``lr`` ahead of the
rear-axle ``base_link`` of ``/odom``) against a 2 mm resampling of the received ``/plan``.
"""

import math
import time

import numpy as np
import pytest
from geometry_msgs.msg import PointStamped, PoseStamped, TwistStamped
from nav_msgs.msg import Odometry, Path as PathMsg
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from scipy.spatial import cKDTree
from std_msgs.msg import Bool, Float64MultiArray

from robolab_ros.launch.harness import Launched, Monitor, graph_env
from robolab_ros.vehicle.lateral_loop import MODE_CODES
from robolab_ros.vehicle.planning import scenario_path
from support import reserve_domain_id, start, stop, wait_for

RTF = 1.0           # the plants at real time, as a vehicle drives (INTERFACES.md "Real time")
LR = 0.155          # racecar rear axle -> CoG (m), config/vehicle.yaml
CONTROL_RATE = 50.0
DIAG = ('t', 'y_e', 'psi_e', 'delta', 'kappa', 's', 'distance_to_end', 'speed_cmd', 'u',
        'mode', 'y_e_front', 'y_m', 'odom_age', 'saturated')
MODES = {0: 'stanley', 1: 'path', 2: 'preview', 3: 'hold', 4: 'stopped', 5: 'lqr', 6: 'mpc'}
PLAN_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def stamp(msg):
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def yaw(q):
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def route_msg(path, step=0.25, frame='odom'):
    """The path sampled every ``step`` m as a nav_msgs/Path, with headings."""
    n = max(int(round(path.length / step)), 1)
    msg = PathMsg()
    msg.header.frame_id = frame
    for s in np.linspace(0.0, path.length, n + 1):
        x, y, h, _ = path.sample(s)
        ps = PoseStamped()
        ps.header.frame_id = frame
        ps.pose.position.x, ps.pose.position.y = float(x), float(y)
        ps.pose.orientation.z, ps.pose.orientation.w = math.sin(h / 2), math.cos(h / 2)
        msg.poses.append(ps)
    return msg


def plan_arrays(msg):
    return (np.array([p.pose.position.x for p in msg.poses]),
            np.array([p.pose.position.y for p in msg.poses]))


class Run:
    """A finished vehicle run: odometry, diagnostics, plan, and the figures of the report."""

    def __init__(self, odom, diag, plan, lines):
        self.lines = lines
        wall = np.array([w for w, _ in odom])
        odom = [m for _, m in odom]
        self.t = np.array([stamp(m) for m in odom])
        self.rtf = float((self.t[-1] - self.t[0]) / (wall[-1] - wall[0]))
        q = [m.pose.pose.orientation for m in odom]
        self.pose = np.array([[m.pose.pose.position.x, m.pose.pose.position.y, yaw(o)]
                              for m, o in zip(odom, q)])
        self.u = np.array([m.twist.twist.linear.x for m in odom])
        self.diag = np.array([m.data for m in diag])
        self.px, self.py = plan_arrays(plan)
        s = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(self.px), np.diff(self.py)))])
        sd = np.linspace(0.0, s[-1], int(s[-1] / 0.002) + 1)
        self.tree = cKDTree(np.c_[np.interp(sd, s, self.px), np.interp(sd, s, self.py)])
        moving = np.nonzero(np.abs(self.u) > 0.05)[0]
        self.t_start = self.t[moving[0]] if moving.size else math.inf
        c, sn = np.cos(self.pose[:, 2]), np.sin(self.pose[:, 2])
        self.cog = self.pose[:, :2] + LR * np.c_[c, sn]
        self.err = self.tree.query(self.cog)[0]

    def col(self, name):
        return self.diag[:, DIAG.index(name)]

    def max_error_after(self, t_skip=1.0):
        return float(self.err[self.t > self.t_start + t_skip].max())

    def rms_error_after(self, t_skip=1.0):
        e = self.err[self.t > self.t_start + t_skip]
        return float(np.sqrt(np.mean(e * e)))

    def final_distance_to_end(self):
        return float(np.hypot(self.cog[-1, 0] - self.px[-1], self.cog[-1, 1] - self.py[-1]))

    def tick_stats(self):
        """(control ticks received / ticks due at CONTROL_RATE over the run, largest interval
        between ticks (s)). A controller that cannot keep up with the plant skips ticks."""
        t = self.col('t')
        due = (t[-1] - t[0]) * CONTROL_RATE + 1
        return float(t.size / due), float(np.diff(t).max())

    def report(self, title):
        ticks, worst = self.tick_stats()
        print(f'\n{title}: CoG lateral error after 1 s: rms {self.rms_error_after():.4f} m, '
              f'max {self.max_error_after():.4f} m, '
              f'final distance to the end {self.final_distance_to_end():.4f} m, '
              f'{self.t[-1] - self.t_start:.2f} s of sim time at a real-time factor of '
              f'{self.rtf:.2f}, control ticks {100 * ticks:.1f} % of those due (largest '
              f'interval {worst:.3f} s), max |delta| {np.abs(self.col("delta")).max():.3f} rad')


def drive(law, path, sets=(), timeout=120.0, extra_topics=(), domain_id=None):
    """Launch the vehicle graph, send ``path`` as the route, wait for the stop; a Run.
    ``domain_id``: a domain reserved by the caller (who runs a driver there), else a new one."""
    d = reserve_domain_id() if domain_id is None else domain_id
    probe = Monitor(d)
    probe.record(Odometry, '/odom')
    probe.record(Float64MultiArray, '/vehicle_lateral_controller/diagnostics')
    for msg_type, topic in extra_topics:
        probe.record(msg_type, topic)
    plans = []
    probe.node.create_subscription(PathMsg, '/plan', plans.append, PLAN_QOS)
    route_pub = probe.node.create_publisher(PathMsg, '/route', PLAN_QOS)
    launched = Launched(['vehicle', '--domain-id', str(d),
                         '--set', 'vehicle_planner.scenario=none',
                         '--set', 'vehicle_planner.use_route_headings=true',
                         '--set', f'vehicle_lateral_controller.law={law}',
                         '--set', f'vehicle_plant.real_time_factor={RTF}', *sets], graph_env(d))
    try:
        def discovered():
            n = probe.node
            return (len(probe.messages('/odom')) > 5 and route_pub.get_subscription_count() > 0
                    and n.count_publishers('/vehicle_lateral_controller/diagnostics') > 0)
        assert wait_for(discovered, 60), launched.output()[-3000:]
        time.sleep(0.5)   # let the writers' side match our readers too
        first = probe.messages('/odom')[-1]
        assert abs(first.twist.twist.linear.x) < 0.01, 'the car waits, braked, for a plan'
        probe.clear('/odom')
        route_pub.publish(route_msg(path))

        def stopped():
            m = probe.messages('/vehicle_lateral_controller/diagnostics')
            return bool(m) and m[-1].data[DIAG.index('mode')] == 4 and \
                abs(m[-1].data[DIAG.index('u')]) < 0.005
        assert wait_for(stopped, timeout), launched.output()[-3000:]
        time.sleep(0.3)
        with probe.lock:
            odom = list(probe.received['/odom'])
        run = Run(odom, probe.messages('/vehicle_lateral_controller/diagnostics'), plans[-1],
                  launched.lines)
        run.extra = {topic: probe.messages(topic) for _, topic in extra_topics}
        # the CoG starts lr ahead of the path's start
        assert run.diag[0, DIAG.index('s')] < LR + 0.05, 'diagnostics recorded from the start'
        return run
    finally:
        launched.interrupt()
        launched.kill()
        probe.close()


DLC = scenario_path('double_lane_change', scale=0.1)
CIRCLE = scenario_path('circle', radius=2.0, angle=2 * math.pi)


@pytest.mark.parametrize('law', ['stanley', 'path', 'lqr', 'mpc'])
@pytest.mark.parametrize('name,path', [('double lane change', DLC), ('circle R = 2 m', CIRCLE)])
def test_racecar_tracks_at_2_mps(law, name, path):
    run = drive(law, path)
    run.report(f'{law} on the {name} at 2 m/s')
    # the plan is the spline through the route: within millimetres of the preset
    sd = np.linspace(0.0, path.length, int(path.length / 0.002) + 1)
    dense = np.array([path.sample(s)[:2] for s in sd])
    dev = cKDTree(dense).query(np.c_[run.px, run.py])[0]
    assert dev.max() < 0.005
    # measured on a quiet 2-core machine (rms / max, m): lane change stanley 0.0017 / 0.0047,
    # path 0.0046 / 0.0133, lqr 0.0026 / 0.0062, mpc 0.0026 / 0.0064; circle stanley
    # 0.0078 / 0.0122, path 0.0126 / 0.0223, lqr 0.0111 / 0.0145, mpc 0.0130 / 0.0165 (the
    # circle's steady offset: (9.53)'s K_us describes the racecar only roughly, bicycle.py).
    # About 2x the worst for a loaded machine, where late ticks add error
    assert run.rms_error_after(1.0) < 0.025
    assert run.max_error_after(1.0) < 0.05
    assert run.final_distance_to_end() < 0.1, 'stops at the end of the plan'
    assert set(run.col('mode')) == {float(MODE_CODES[law]), float(MODE_CODES['stopped'])}
    ticks, _ = run.tick_stats()
    assert ticks > 0.75, 'the controller keeps up with the plant (skips few ticks)'
    assert np.all(np.abs(run.col('speed_cmd')) <= 2.0 + 1e-9)


def test_lead_vehicle_blocks_the_lane_and_control_switches_bumplessly():
    run = drive('auto', DLC, sets=('--set', 'vehicle_plant.lane_blocked_from=3.0',
                                   '--set', 'vehicle_plant.lane_blocked_until=6.5'),
                extra_topics=((Bool, '/lane_visible'), (PointStamped, '/lead_vehicle')))
    run.report('auto (path / preview) on the double lane change, lane hidden 3.0-6.5 m')
    mode, delta, t = run.col('mode'), run.col('delta'), run.col('t')
    seq = [int(m) for i, m in enumerate(mode) if i == 0 or m != mode[i - 1]]
    assert [MODES[m] for m in seq] == ['path', 'preview', 'path', 'stopped'], seq
    switches = np.nonzero(np.diff(mode) != 0)[0] + 1
    s_sw = run.col('s')[switches[:2]]
    print('switches at s =', np.round(s_sw, 3), 'm; t =', np.round(t[switches] - t[0], 2), 's')
    # the plant blocks by the arc length of base_link, s of the diagnostics is the CoG's
    assert 3.0 + LR - 0.05 < s_sw[0] < 3.0 + LR + 0.6, 'to preview when the lane is hidden'
    assert s_sw[1] > 6.5 + LR + 2.0 * 0.5, 'back to path after t_return (0.5 s) of lane'
    steady = t > t[0] + 1.0
    jumps = np.abs(np.diff(delta))[steady[1:]]
    around = np.concatenate([np.abs(np.diff(delta[max(i - 5, 0):i + 6])) for i in switches])
    print(f'largest steering step between ticks: {jumps.max():.4f} rad overall, '
          f'{around.max():.4f} rad within 5 ticks of a switch')
    assert around.max() < 0.05 and jumps.max() < 0.05
    lanes = [m.data for m in run.extra['/lane_visible']]
    assert False in lanes and True in lanes
    lead = np.array([[m.point.x, m.point.y] for m in run.extra['/lead_vehicle']])
    assert np.median(lead[:, 0]) == pytest.approx(1.0, abs=0.1), 'lead 1 m ahead (headway)'
    assert run.max_error_after(1.0) < 0.15


def test_planner_preset_and_bad_routes_rejected():
    """--plant none: planner and controller only, on wall time."""
    d = reserve_domain_id()
    probe = Monitor(d)
    plans = []
    probe.node.create_subscription(PathMsg, '/plan', plans.append, PLAN_QOS)
    route_pub = probe.node.create_publisher(PathMsg, '/route', PLAN_QOS)
    launched = Launched(['vehicle', '--domain-id', str(d), '--plant', 'none',
                         '--set', 'vehicle_planner.scenario=double_lane_change'], graph_env(d))
    try:
        assert wait_for(lambda: plans, 60), launched.output()[-3000:]
        x, y = plan_arrays(plans[-1])
        np.testing.assert_allclose(x, DLC.x, atol=1e-9)
        np.testing.assert_allclose(y, DLC.y, atol=1e-9)
        assert plans[-1].header.frame_id == 'odom'
        assert wait_for(lambda: route_pub.get_subscription_count() > 0, 30)
        one = route_msg(DLC)
        one.poses = one.poses[:1]
        nan = route_msg(DLC)
        nan.poses[3].pose.position.y = float('nan')
        rep = route_msg(DLC)
        rep.poses.insert(4, rep.poses[4])
        frame = route_msg(DLC, frame='map')
        for bad in (one, nan, rep, frame):
            route_pub.publish(bad)
            time.sleep(0.3)
        assert wait_for(lambda: launched.output().count('rejected /route') >= 4, 20), \
            launched.output()[-3000:]
        out = launched.output()
        assert 'at least 2 waypoints; got 1' in out
        assert 'waypoint 3 is not finite' in out
        assert 'waypoints 4 and 5 repeat' in out
        assert "frame 'map'; expected 'odom'" in out
        assert len(plans) == 1, 'a rejected route leaves the last plan'
        good = route_msg(scenario_path('straight', length=3.0), step=1.0)
        route_pub.publish(good)
        assert wait_for(lambda: len(plans) == 2, 20)
        x, y = plan_arrays(plans[-1])
        assert x[-1] == pytest.approx(3.0) and np.abs(y).max() < 1e-9
        assert np.max(np.diff(x)) <= 0.05 + 1e-9, 'dense: every 0.05 m'
    finally:
        launched.interrupt()
        launched.kill()
        probe.close()


def test_plant_brakes_on_stale_reference_and_drops_bad_ones():
    d = reserve_domain_id()
    probe = Monitor(d)
    probe.record(Odometry, '/odom')
    plant = start(['python', '-m', 'sim_nodes.vehicle_plant', '--ros-args', '-p',
                   'real_time_factor:=1.0'], graph_env(d))
    try:
        assert wait_for(lambda: len(probe.messages('/odom')) > 10, 60)
        pub = probe.node.create_publisher(
            TwistStamped, '/bicycle_steering_controller/reference',
            QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
        assert probe.wait_subscribers(pub)
        ref = TwistStamped()
        ref.twist.linear.x, ref.twist.angular.z = 1.0, 0.0
        bad = TwistStamped()
        bad.twist.linear.x = float('nan')
        t_end = time.monotonic() + 2.0
        while time.monotonic() < t_end:          # 4 s of sim time at 1 m/s, bad ones mixed in
            pub.publish(ref)
            time.sleep(0.01)
            pub.publish(bad)
            time.sleep(0.01)
        u_driving = probe.messages('/odom')[-1].twist.twist.linear.x
        t_last = stamp(probe.messages('/odom')[-1])
        assert u_driving == pytest.approx(1.0, abs=0.1), 'drives at the last valid reference'
        assert wait_for(lambda: stamp(probe.messages('/odom')[-1]) > t_last + 2.5, 30)
        msgs = probe.messages('/odom')
        t = np.array([stamp(m) for m in msgs])
        u = np.array([m.twist.twist.linear.x for m in msgs])
        assert np.all(np.abs(u[t > t_last + 2.0]) < 0.01), 'braked to a stop'
        coasting = (t > t_last - 1.0) & (t < t_last + 0.9)
        assert np.all(u[coasting] > 0.5), 'no brake before reference_timeout (1 s)'
        assert plant.poll() is None
    finally:
        code, out = stop(plant)
        probe.close()
    assert 'dropped reference: non-finite linear.x = nan' in out
    assert 'braking to a stop' in out
    assert code == 0, out[-2000:]


def test_diff_drive_square_shows_odometry_drift():
    """A 2 m square driven on the encoder odometry: where (9.19) thinks the husky is vs where
    the simulator has it."""
    d = reserve_domain_id()
    probe = Monitor(d)
    probe.record(Odometry, '/odom')
    probe.record(Odometry, '/ground_truth/odom')
    launched = Launched(['diff_drive', '--domain-id', str(d),
                         '--set', f'diff_drive_plant.real_time_factor={RTF}'], graph_env(d))
    pub = probe.node.create_publisher(TwistStamped, '/diff_drive_controller/cmd_vel', 10)
    side, v, w = 2.0, 0.5, 0.5
    try:
        assert wait_for(lambda: len(probe.messages('/ground_truth/odom')) > 10, 60), \
            launched.output()[-3000:]
        assert probe.wait_subscribers(pub)

        def last():
            o, g = probe.messages('/odom')[-1], probe.messages('/ground_truth/odom')[-1]
            return (np.array([o.pose.pose.position.x, o.pose.pose.position.y,
                              yaw(o.pose.pose.orientation)]),
                    np.array([g.pose.pose.position.x, g.pose.pose.position.y,
                              yaw(g.pose.pose.orientation)]))

        def command(lin, ang):
            msg = TwistStamped()
            msg.twist.linear.x, msg.twist.angular.z = lin, ang
            pub.publish(msg)

        def until(remaining, lin, ang, timeout=60.0):
            # full speed, slowing down over the last 0.2 m / 0.2 rad (odometry says)
            t_end = time.monotonic() + timeout
            while (left := remaining()) > 0 and time.monotonic() < t_end:
                f = min(1.0, max(0.1, left / 0.2))
                command(f * lin, f * ang)
                time.sleep(0.005)
            command(0.0, 0.0)
            time.sleep(0.3)

        corners = [last()]
        heading = corners[0][0][2]
        for k in range(4):
            start_xy = last()[0][:2]
            until(lambda: side - np.hypot(*(last()[0][:2] - start_xy)), v, 0.0)
            heading += math.pi / 2
            until(lambda: -math.remainder(last()[0][2] - heading, 2 * math.pi), 0.0, w)
            corners.append(last())
        time.sleep(0.3)
        odo, truth = last()
    finally:
        launched.interrupt()
        launched.kill()
        probe.close()
    print('\ncorner  odometry (x, y, theta)       ground truth (x, y, theta)')
    for k, (o, g) in enumerate(corners):
        print(f'{k}       ({o[0]:6.3f}, {o[1]:6.3f}, {o[2]:6.3f})   '
              f'({g[0]:6.3f}, {g[1]:6.3f}, {g[2]:6.3f})')
    drift = float(np.hypot(*(odo[:2] - truth[:2])))
    dtheta = abs(math.remainder(odo[2] - truth[2], 2 * math.pi))
    print(f'after the square ({4 * side:.0f} m + 4 turns): odometry closes within '
          f'{np.hypot(*(odo[:2] - corners[0][0][:2])):.3f} m of its start; drift against '
          f'ground truth {drift:.3f} m, {math.degrees(dtheta):.1f} deg')
    # the odometry believes it drove the square ...
    assert np.hypot(*(odo[:2] - corners[0][0][:2])) < 0.1
    # ... the skid-steer slid: a measurable drift, bounded
    assert 0.05 < drift < 2.0
    assert 0.05 < dtheta < 1.2


def test_shipped_configs_resolve_and_bad_parameters_exit_2():
    import os
    import subprocess
    import sys

    from robolab_ros.launch.diff_drive import GRAPH as DIFF_DRIVE
    from robolab_ros.launch.graph import config_dir, load_config, resolve_parameters
    from robolab_ros.launch.vehicle import GRAPH as VEHICLE

    out = resolve_parameters(VEHICLE, load_config(os.path.join(config_dir(), 'vehicle.yaml')))
    assert set(out) == {'vehicle_plant', 'vehicle_planner', 'vehicle_lateral_controller'}
    assert out['vehicle_plant']['max_steer'] == out['vehicle_lateral_controller']['max_steer']
    assert out['vehicle_lateral_controller']['lr'] == LR
    # one K_us: the identified racecar value in the config, the node's default and the preset
    from robolab_ros.nodes.vehicle_lateral_controller import PARAMETERS
    from robolab_ros.vehicle.bicycle import RACECAR, RACECAR_K_US
    assert out['vehicle_lateral_controller']['k_us'] == pytest.approx(RACECAR_K_US, abs=1e-12)
    assert PARAMETERS['k_us'].default == pytest.approx(RACECAR.K_us, abs=1e-12)
    out = resolve_parameters(DIFF_DRIVE,
                             load_config(os.path.join(config_dir(), 'diff_drive.yaml')))
    assert out['diff_drive_plant']['robot_description'] == 'husky'
    for args, fragment in (
            (['vehicle_lateral_controller.law=bogus'],
             "'stanley', 'path', 'preview', 'auto', 'lqr', 'mpc'"),
            (['vehicle_lateral_controller.mpc_horizon=0'], "'mpc_horizon'"),
            (['vehicle_lateral_controller.lqr_q=[1.0,0.0,-1.0,0.0]'], "'lqr_q'"),
            (['vehicle_planner.scenario=figure8'], "'double_lane_change'"),
            (['vehicle_plant.reference_timeout=0'], "'reference_timeout'")):
        cmd = [sys.executable, '-m', 'robolab_ros.cli', 'launch', 'vehicle']
        for a in args:
            cmd += ['--set', a]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=60)
        lines = [x for x in r.stderr.splitlines() if x.strip()]
        assert r.returncode == 2 and len(lines) == 1 and fragment in lines[0], r.stderr

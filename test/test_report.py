"""robolab report: the plotted series equal the bag's messages read independently.

The sample bags are read a second time with ``mcap`` + ``mcap-ros2-support`` (not rosbags,
which the report uses), and what the figures draw is compared with those messages. Bags the
sample runs do not cover (``/diagnostics``, a ``--plant none`` run) are written here with
rosbags' writer.
"""

import math
import os

import numpy as np
import pytest

from robolab_ros.plotting.figure import find_artist
from robolab_ros.report import figures as F
from robolab_ros.report import series as S
from robolab_ros.report.cli import main as report_main
from robolab_ros.report.html import write_report
from robolab_ros.ros import topics as T

BAGS = os.path.join(os.path.dirname(__file__), '..', 'bags')
VEHICLE = os.path.join(BAGS, 'vehicle')
MANIPULATOR = os.path.join(BAGS, 'manipulator')
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'


def stamp(header):
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def mcap_messages(bag, topics):
    """{topic: [(log_time s, msg)]} decoded by mcap-ros2-support, in file order."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = {t: [] for t in topics}
    for name in sorted(p for p in os.listdir(bag) if p.endswith('.mcap')):
        with open(os.path.join(bag, name), 'rb') as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _, channel, message, msg in reader.iter_decoded_messages(topics=list(topics)):
                out[channel.topic].append((message.log_time * 1e-9, msg))
    return out


def drawn(fig, gid):
    (artist,) = find_artist(fig, gid)
    return np.asarray(artist.get_xdata(), float), np.asarray(artist.get_ydata(), float)


@pytest.fixture(scope='module')
def vehicle_bag():
    return S.load_bag(VEHICLE)


@pytest.fixture(scope='module')
def vehicle_ref():
    return mcap_messages(VEHICLE, [T.ODOM, T.PLAN, T.ROUTE, T.LATERAL_DIAGNOSTICS])


@pytest.fixture(scope='module')
def manipulator_bag():
    return S.load_bag(MANIPULATOR)


@pytest.fixture(scope='module')
def manipulator_ref():
    return mcap_messages(MANIPULATOR, [T.JOINT_STATES, T.JOINT_TRAJECTORY, T.ENDPOINT_POSE,
                                       T.ENDPOINT_TRAJECTORY])


# -- vehicle --------------------------------------------------------------------------------

def test_plotted_path_is_the_bags_odom_plan_and_route(vehicle_bag, vehicle_ref):
    fig = F.vehicle_path_figure(S.vehicle_path(vehicle_bag))
    x, y = drawn(fig, 'odom_path')
    odom = [m for _, m in vehicle_ref[T.ODOM]]
    assert len(odom) == 626 and x.size == len(odom)
    assert np.array_equal(x, [m.pose.pose.position.x for m in odom])
    assert np.array_equal(y, [m.pose.pose.position.y for m in odom])
    plan = vehicle_ref[T.PLAN][-1][1]
    px, py = drawn(fig, 'plan_path')
    assert np.array_equal(px, [p.pose.position.x for p in plan.poses])
    assert np.array_equal(py, [p.pose.position.y for p in plan.poses])
    rx, _ = drawn(fig, 'route_path')
    assert np.array_equal(rx, [p.pose.position.x for p in vehicle_ref[T.ROUTE][-1][1].poses])


def test_lateral_errors_are_the_controllers_diagnostics_against_arc_length(vehicle_bag,
                                                                           vehicle_ref):
    fig = F.lateral_figure(S.lateral_diagnostics(vehicle_bag))
    rows = np.array([m.data for _, m in vehicle_ref[T.LATERAL_DIAGNOSTICS]])
    labels = vehicle_ref[T.LATERAL_DIAGNOSTICS][0][1].layout.dim[0].label.split(',')
    col = {k: rows[:, i] for i, k in enumerate(labels)}
    s, ye = drawn(fig, 'y_e')
    assert np.array_equal(s, col['s']) and np.allclose(ye, 1e3 * col['y_e'], rtol=1e-15)
    _, pe = drawn(fig, 'psi_e')
    assert np.allclose(pe, np.degrees(col['psi_e']), rtol=1e-15)
    t, delta = drawn(fig, 'delta')
    assert np.array_equal(t, col['t']) and np.allclose(delta, np.degrees(col['delta']))
    # the summary's max |y_e| is the demo's figure: after the first second of motion
    after = col['t'] >= col['t'][np.flatnonzero(np.abs(col['u']) > 0.05)[0]] + 1.0
    (m,) = [r for r in S.lateral_metrics(S.lateral_diagnostics(vehicle_bag))
            if r.name == 'max |y_e|']
    assert m.value == np.max(np.abs(col['y_e'][after]))


def test_mode_plot_follows_the_mode_topic(vehicle_bag):
    cm = S.controller_mode(vehicle_bag)
    fig = F.mode_figure(cm, vehicle_bag.start)
    _, idx = drawn(fig, 'mode')
    assert [cm.names[int(i)] for i in idx] == list(cm.modes)
    assert cm.modes[-1] == 'stopped' and 'path' in cm.names


def test_topic_rates_count_every_arrival(vehicle_bag, vehicle_ref):
    timing = S.topic_timing(vehicle_bag)
    odom_t = np.array([t for t, _ in vehicle_ref[T.ODOM]])
    tt = timing[T.ODOM]
    assert np.allclose(tt.dt, np.diff(odom_t), atol=1e-12)
    widths = np.diff(tt.bin_t)[0]
    assert np.sum(tt.rate * widths) == pytest.approx(odom_t.size)
    fig = F.intervals_figure(timing)
    (hist,) = find_artist(fig, f'interval/{T.ODOM}')
    assert hist.get_data().values.sum() == odom_t.size - 1
    assert T.PLAN not in timing          # one message: no rate


# -- manipulator ----------------------------------------------------------------------------

def test_joint_plot_draws_joint_states_and_the_trajectorys_points(manipulator_bag,
                                                                  manipulator_ref):
    jt = S.joint_tracking(manipulator_bag)
    fig = F.joints_figure(jt, t0=0.0)
    states = [m for _, m in manipulator_ref[T.JOINT_STATES]]
    t, q1 = drawn(fig, f'q/{jt.names[0]}')
    assert np.array_equal(t, [stamp(m.header) for m in states])
    assert np.array_equal(q1, [m.position[0] for m in states])
    # at the trajectory's point times the reference is the point (JTC interpolation)
    (traj,) = [m for _, m in manipulator_ref[T.JOINT_TRAJECTORY]]
    start = stamp(traj.header)
    times = np.array([start + p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
                      for p in traj.points])
    hits = 0
    for j, name in enumerate(jt.names):
        tr, ref = drawn(fig, f'q_ref/{name}')
        for tp, p in zip(times, traj.points):
            k = np.flatnonzero(np.abs(tr - tp) < 1e-7)
            if k.size:
                assert ref[k[0]] == pytest.approx(p.positions[j], abs=1e-9)
                hits += 1
        _, err = drawn(fig, f'error/{name}')
        assert np.allclose(err, 1e3 * (ref - drawn(fig, f'q/{name}')[1]))
        assert ref[-1] == pytest.approx(traj.points[-1].positions[j], abs=1e-12)
        assert np.all(ref[tr < start] == ref[0])        # the hold before the start
    assert hits > 7 * 50
    assert jt.starts == (start,) and not jt.rejected


def test_joint_metrics_step_from_step_metrics(manipulator_bag):
    from robolab_ros.control.lti import step_metrics

    jt = S.joint_tracking(manipulator_bag)
    rows = {r.name: r for r in S.joint_metrics(jt)}
    assert rows['RMS tracking error (all joints)'].value == pytest.approx(
        math.sqrt(np.mean(jt.error ** 2)))
    keep = jt.t >= jt.starts[0]
    m = step_metrics(jt.t[keep], jt.q[keep][:, 0], final_value=jt.goal[0])
    assert rows[f'{jt.names[0]} settling time (2 %)'].value == m.settling_time
    assert rows['final max |q - goal|'].value < 1e-6           # the demo's pass criterion


def test_endpoint_error_against_the_cartesian_trajectory(manipulator_bag, manipulator_ref):
    et = S.endpoint_tracking(manipulator_bag)
    poses = [m for _, m in manipulator_ref[T.ENDPOINT_POSE]]
    assert np.array_equal(et.p[:, 0], [m.pose.position.x for m in poses])
    assert np.allclose(et.position_error, np.linalg.norm(et.p_ref - et.p, axis=1))
    (traj,) = [m for _, m in manipulator_ref[T.ENDPOINT_TRAJECTORY]]
    start = stamp(traj.header)
    last = traj.points[-1].transforms[0]
    assert et.p_ref[-1].tolist() == [last.translation.x, last.translation.y, last.translation.z]
    for p in traj.points[::25]:
        tp = start + p.time_from_start.sec + p.time_from_start.nanosec * 1e-9
        k = np.flatnonzero(np.abs(et.t - tp) < 1e-7)
        if k.size:
            tr = p.transforms[0].translation
            assert et.p_ref[k[0]] == pytest.approx([tr.x, tr.y, tr.z], abs=1e-12)
    # orientation error: angle between quaternions, checked on a known pair
    qa = np.array([[1.0, 0.0, 0.0, 0.0]])
    qb = np.array([[math.cos(0.15), 0.0, 0.0, math.sin(0.15)]])
    assert S.quat_angle(qa, -qb)[0] == pytest.approx(0.3)
    fig = F.endpoint_figure(et)
    assert np.array_equal(drawn(fig, 'path_xz')[1], et.p[:, 2])


# -- synthetic bags: /diagnostics, a --plant none run ---------------------------------------

def write_bag(path, messages):
    """A rosbag2 (MCAP) bag of ``[(topic, msgtype, t_s, msg)]`` written with rosbags."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    conns = {}
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        for topic, msgtype, t, msg in messages:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, msgtype, typestore=store)
            w.write(conns[topic], int(round(t * 1e9)), store.serialize_cdr(msg, msgtype))
    return store


def _types():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY).types


def diag_msg(t, fraction, p50):
    ty = _types()
    stamp_ = ty['builtin_interfaces/msg/Time'](sec=int(t), nanosec=int(round((t % 1) * 1e9)))
    kv = ty['diagnostic_msgs/msg/KeyValue']
    status = ty['diagnostic_msgs/msg/DiagnosticStatus'](
        level=0, name='manipulator_plant', message='ok', hardware_id='',
        values=[kv(key='answered fraction', value=f'{fraction:.4g}'),
                kv(key='tick p50 (us)', value=f'{p50:.4g}'), kv(key='holding', value='false')])
    header = ty['std_msgs/msg/Header'](stamp=stamp_, frame_id='')
    return ty['diagnostic_msgs/msg/DiagnosticArray'](header=header, status=[status])


def test_diagnostics_plot_answered_fraction_and_tick_times(tmp_path):
    fractions = [0.9, 0.95, 0.99, 1.0]
    msgs = [(T.DIAGNOSTICS, 'diagnostic_msgs/msg/DiagnosticArray', 1.0 + k,
             diag_msg(1.0 + k, f, 100.0 + 10 * k)) for k, f in enumerate(fractions)]
    write_bag(tmp_path / 'diag', msgs)
    nodes = S.node_diagnostics(S.load_bag(tmp_path / 'diag'))
    nd = nodes['manipulator_plant']
    assert nd.t.tolist() == [1.0, 2.0, 3.0, 4.0] and 'holding' not in nd.values
    fig = F.diagnostics_figure(nodes)
    assert drawn(fig, 'answered/manipulator_plant')[1].tolist() == fractions
    assert drawn(fig, 'tick p50 (us)/manipulator_plant')[1].tolist() == [100, 110, 120, 130]


def plant_none_bag(path):
    """What a ``--plant none`` vehicle run records with no driver: the planner's and the
    controller's topics, /diagnostics, no /odom, no /clock."""
    ty = _types()
    pose = ty['geometry_msgs/msg/PoseStamped']
    header = ty['std_msgs/msg/Header'](stamp=ty['builtin_interfaces/msg/Time'](sec=0, nanosec=0),
                                       frame_id='odom')
    point = ty['geometry_msgs/msg/Point']
    quat = ty['geometry_msgs/msg/Quaternion']
    path_msg = ty['nav_msgs/msg/Path'](header=header, poses=[
        pose(header=header, pose=ty['geometry_msgs/msg/Pose'](
            position=point(x=float(x), y=0.0, z=0.0), orientation=quat(x=0.0, y=0.0, z=0.0,
                                                                       w=1.0)))
        for x in range(5)])
    msgs = [(T.ROUTE, 'nav_msgs/msg/Path', 0.0, path_msg),
            (T.PLAN, 'nav_msgs/msg/Path', 0.1, path_msg)]
    msgs += [(T.LATERAL_MODE, 'std_msgs/msg/String', 0.2 + 0.02 * k,
              ty['std_msgs/msg/String'](data='stopped')) for k in range(50)]
    msgs += [(T.DIAGNOSTICS, 'diagnostic_msgs/msg/DiagnosticArray', 1.0 + k,
              diag_msg(1.0 + k, 0.0, 50.0)) for k in range(2)]
    write_bag(path, sorted(msgs, key=lambda m: m[2]))


def test_report_of_a_plant_none_run_names_what_is_missing(tmp_path, capsys):
    plant_none_bag(tmp_path / 'none')
    assert report_main([str(tmp_path / 'none'), '-o', str(tmp_path / 'out')]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f'wrote {tmp_path / "out" / "index.html"} (4 plots)'
    assert '  not plotted: path driven vs /plan and /route: the bag has no /odom (the path ' \
           'driven)' in out
    assert any(line.startswith('  not plotted: lateral and heading error') and
               T.LATERAL_DIAGNOSTICS in line for line in out)
    assert any(line.startswith('  not plotted: manipulator: the bag has none of') for line in out)
    page = (tmp_path / 'out' / 'index.html').read_text()
    for png in ('mode.png', 'rates.png', 'intervals.png', 'diagnostics.png'):
        assert f'src="{png}"' in page and (tmp_path / 'out' / png).stat().st_size > 5000
    assert 'the bag has no /odom (the path driven)' in page


# -- whole reports, errors ------------------------------------------------------------------

@pytest.mark.parametrize('name, pngs', [
    ('vehicle', {'path', 'lateral', 'mode', 'rates', 'intervals'}),
    ('manipulator', {'joints', 'endpoint', 'force', 'commands', 'rates', 'intervals'}),
])
def test_report_of_a_sample_bag_writes_every_plot_its_topics_allow(name, pngs, tmp_path,
                                                                   request):
    rep = write_report(request.getfixturevalue(f'{name}_bag'), tmp_path / 'r')
    assert {p[:-4] for p in rep.pngs} == pngs
    page = rep.index.read_text()
    for png in rep.pngs:
        data = (tmp_path / 'r' / png).read_bytes()
        assert data.startswith(PNG_MAGIC) and len(data) > 5000
        assert f'src="{png}"' in page
    assert rep.metrics and all(m.name in page for m in rep.metrics)
    # neither sample bag has /diagnostics: one line says so, on the page too
    assert [m for m in rep.missing_lines if m.startswith('answered fraction')] == [
        "answered fraction and tick times (/diagnostics): the bag has no /diagnostics (the "
        "nodes' rates, tick times and answered fraction)"]


def test_a_path_that_is_not_a_bag_is_one_line(tmp_path, capsys):
    (tmp_path / 'notes.txt').write_text('hello')
    (tmp_path / 'empty').mkdir()
    for path, why in ((tmp_path / 'notes.txt', 'is not a rosbag2 directory'),
                      (tmp_path / 'empty', 'has no metadata.yaml'),
                      (tmp_path / 'nope', 'does not exist')):
        assert report_main([str(path), '-o', str(tmp_path / 'out')]) == 1
        err = capsys.readouterr().err
        assert err == f'robolab report: error: bag {path} {why}\n'
    assert not (tmp_path / 'out').exists()

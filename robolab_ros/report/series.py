"""What a report plots, computed from a bag without drawing anything (pure functions).

:func:`load_bag` reads a rosbag2 directory with ``rosbags`` once: the arrival time of every
message (bag time, the recorder's clock) and the decoded messages of the topics the plots
use. Every other function takes that :class:`BagData` and returns plain arrays in a frozen
dataclass, or raises :class:`MissingData` naming the topic it lacks -- so the report can say so
in one line and go on with the other plots.

Time bases: series of stamped messages use ``header.stamp`` (the graph's clock, sim time in
simulation); unstamped ones (commands, the lateral controller's mode) and the timing plots use
the bag time. Both are on the graph clock in a bag recorded with ``--use-sim-time`` / by
``robolab launch --record``.

References, from the core:

- joints: the recorded ``/joint_trajectory_controller/joint_trajectory`` messages executed by
  the joint controller's own :class:`~robolab_ros.trajectories.execution.TrajectoryExecutor`
  (JTC interpolation and start-time rules) at the ``/joint_states`` stamps, each trajectory
  handed over when the recorder received it;
- endpoint: ``/endpoint_controller/reference`` when recorded, else the recorded
  ``/endpoint_controller/trajectory`` (positions interpolated linearly between its 10 ms
  points, orientations by :func:`~robolab_ros.rotations.slerp`);
- vehicle errors: the lateral controller's own ``/vehicle_lateral_controller/diagnostics``
  (its columns named by ``layout.dim[0].label``);
- metrics: :func:`~robolab_ros.control.lti.step_metrics` (2.3.2) for overshoot and settling.
"""

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robolab_ros.bag.errors import BagError
from robolab_ros.ros import topics as T

__all__ = ['MissingData', 'BagData', 'load_bag', 'DECODED', 'joint_tracking',
           'endpoint_tracking', 'force_tracking', 'commands_and_efforts', 'vehicle_path',
           'lateral_diagnostics', 'controller_mode', 'topic_timing', 'node_diagnostics',
           'summary_metrics']

#: Topics whose messages :func:`load_bag` decodes (the others are only counted and timed).
DECODED = (T.JOINT_STATES, T.JOINT_TRAJECTORY, T.ENDPOINT_POSE, T.ENDPOINT_REFERENCE,
           T.ENDPOINT_TRAJECTORY, T.ENDPOINT_WRENCH, T.WRENCH_REFERENCE, T.FORCE_TORQUE,
           *T.COMMAND_TOPICS.values(), T.GOAL_JOINTS, T.ODOM, T.PLAN, T.ROUTE,
           T.BICYCLE_REFERENCE, T.LATERAL_DIAGNOSTICS, T.LATERAL_MODE, T.DIAGNOSTICS)


class MissingData(BagError):
    """The bag lacks what a plot needs; the message names the topic(s)."""


@dataclass
class BagData:
    """A bag read once.

    Attributes
    ----------
    path : str
    types : dict topic -> message type (every topic of the bag, also empty ones)
    times : dict topic -> ndarray of arrival times, s of bag time (every topic)
    messages : dict topic -> list of (bag time s, decoded message) (the :data:`DECODED` ones)
    start : float
        First bag time (s), the origin of the time axes.
    """

    path: str
    types: dict
    times: dict
    messages: dict = field(default_factory=dict)
    start: float = 0.0

    def has(self, topic):
        """True when the bag holds at least one message of ``topic``."""
        return len(self.times.get(topic, ())) > 0

    def require(self, *topics, why=''):
        """Raise :class:`MissingData` naming the topics without messages."""
        missing = [t for t in topics if not self.has(t)]
        if missing:
            what = 'no messages on' if all(t in self.types for t in missing) else 'no'
            raise MissingData(f'the bag has {what} {", ".join(missing)}' +
                              (f' ({why})' if why else ''))

    def msgs(self, topic):
        return self.messages.get(topic, [])


def load_bag(path, decode=DECODED):
    """Read bag directory ``path`` (rosbags): arrival times of all, messages of ``decode``.

    Raises
    ------
    BagError
        One line: the path is not a rosbag2 directory, or its files cannot be read.
    """
    from rosbags.typesys import Stores, get_typestore

    from robolab_ros.bag.storage import open_reader

    path = Path(path)
    reader = open_reader(path)     # BagError: not a bag, no metadata, corrupt
    store = get_typestore(Stores.ROS2_JAZZY)
    try:
        for conn in reader.connections:   # a custom type: register its definition from the bag
            if conn.msgtype not in store.fielddefs and conn.msgdef.data:
                from rosbags.typesys import get_types_from_msg
                try:
                    store.register(get_types_from_msg(conn.msgdef.data, conn.msgtype))
                except Exception:  # noqa: BLE001 - an undecodable type is only counted
                    pass
        types = {c.topic: c.msgtype for c in reader.connections}
        times = {t: [] for t in types}
        messages = {t: [] for t in types if t in decode}
        for conn, stamp_ns, raw in reader.messages():
            t = stamp_ns * 1e-9
            times[conn.topic].append(t)
            if conn.topic in messages:
                messages[conn.topic].append((t, store.deserialize_cdr(raw, conn.msgtype)))
    except BagError:
        raise
    except Exception as exc:  # noqa: BLE001 - any defect of a storage file is one error
        raise BagError(f'bag {path} cannot be read ({type(exc).__name__}: '
                       f'{str(exc).splitlines()[0] if str(exc) else exc!r})') from None
    finally:
        reader.close()
    times = {k: np.asarray(v, dtype=float) for k, v in times.items()}
    starts = [v[0] for v in times.values() if v.size]
    return BagData(path=str(path), types=types, times=times, messages=messages,
                   start=min(starts) if starts else 0.0)


def _stamp(header):
    return header.stamp.sec + header.stamp.nanosec * 1e-9


# ---------------------------------------------------------------------------------------------
# manipulator
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class JointTracking:
    """Measured and reference joint positions at the /joint_states stamps.

    ``t`` (N,) s of the graph clock; ``q``, ``q_ref``, ``error`` = q_ref - q (N, n) rad;
    ``names`` the joints in /joint_states order; ``starts`` the trajectories' start times
    (s) and ``goal`` the last trajectory's last point (rad, (n,)); ``rejected`` says which
    recorded trajectories the executor refused and why.
    """

    t: np.ndarray
    names: tuple
    q: np.ndarray
    q_ref: np.ndarray
    error: np.ndarray
    starts: tuple
    goal: np.ndarray
    rejected: tuple = ()


def joint_tracking(bag):
    """Joint positions against the trajectory reference (see the module docstring)."""
    from robolab_ros.trajectories.execution import RawTrajectory, TrajectoryExecutor, \
        TrajectoryRejected, validate_trajectory

    bag.require(T.JOINT_STATES, why='measured joint positions')
    bag.require(T.JOINT_TRAJECTORY, why='the joint reference')
    states = bag.msgs(T.JOINT_STATES)
    names = tuple(states[0][1].name)
    n = len(names)
    trajs = list(bag.msgs(T.JOINT_TRAJECTORY))
    ex = TrajectoryExecutor(n, joint_names=names)
    t_out, q_out, ref_out, starts, rejected = [], [], [], [], []
    goal = None
    k = 0
    for t_bag, js in states:
        if tuple(js.name) != names or len(js.position) != n:
            continue
        t = _stamp(js.header)
        q = np.asarray(js.position, dtype=float)
        qd = np.asarray(js.velocity, dtype=float) if len(js.velocity) == n else np.zeros(n)
        while k < len(trajs) and trajs[k][0] <= t_bag:
            msg = trajs[k][1]
            raw = RawTrajectory(tuple(msg.joint_names), _stamp(msg.header),
                                [(p.time_from_start.sec + p.time_from_start.nanosec * 1e-9,
                                  p.positions, p.velocities, p.accelerations)
                                 for p in msg.points])
            hold = ex.desired_position()
            try:
                tr = validate_trajectory(raw, joints=names, now=t,
                                         hold=q if hold is None else hold,
                                         allow_partial_joints_goal=True)
            except TrajectoryRejected as exc:
                rejected.append(f'trajectory received at {t_bag - bag.start:.3f} s: {exc}')
            else:
                ex.set_trajectory(tr)
                starts.append(tr.start_time if tr.start_time else t)
                goal = tr.q[-1].copy()
            k += 1
        s = ex.update(t, q, qd)
        t_out.append(t)
        q_out.append(q)
        ref_out.append(s.q)
    if goal is None:
        raise MissingData(f'no recorded {T.JOINT_TRAJECTORY} could be executed: '
                          f'{rejected[0] if rejected else "none arrived during the states"}')
    q, ref = np.array(q_out), np.array(ref_out)
    return JointTracking(t=np.array(t_out), names=names, q=q, q_ref=ref, error=ref - q,
                         starts=tuple(starts), goal=goal, rejected=tuple(rejected))


def _quat_wxyz(o):
    return np.array([o.w, o.x, o.y, o.z], dtype=float)


def quat_angle(qa, qb):
    """Rotation angle (rad) between unit quaternions (w, x, y, z), rows of (N, 4) arrays.

    The angle between the 4-vectors is theta = 2 atan2(|qa - s qb|, |qa + s qb|),
    s = sign(qa . qb) (the short way, (8.27)); the rotation between the orientations is
    twice that, 4 atan2(...), in [0, pi].
    """
    qa, qb = np.atleast_2d(qa), np.atleast_2d(qb)
    s = np.where(np.sum(qa * qb, axis=1) < 0, -1.0, 1.0)[:, None]
    return 4.0 * np.arctan2(np.linalg.norm(qa - s * qb, axis=1),
                            np.linalg.norm(qa + s * qb, axis=1))


@dataclass(frozen=True)
class EndpointTracking:
    """Endpoint position p, reference p_ref (N, 3) m in the base frame; errors: position norm
    (m) and orientation angle (rad) at the pose stamps ``t`` (s); ``source`` is the reference
    topic."""

    t: np.ndarray
    p: np.ndarray
    p_ref: np.ndarray
    position_error: np.ndarray
    orientation_error: np.ndarray
    frame: str
    source: str


def _sample_multidof(trajs, t):
    """Position (3,) and quaternion (4,) of the recorded Cartesian trajectories at time t: the
    latest-received trajectory that has started by t (else the first), clamped to its ends."""
    from robolab_ros.rotations import slerp

    chosen = trajs[0]
    for tr in trajs:
        if tr[0] <= t:
            chosen = tr
    start, tau, P, Q = chosen
    x = t - start
    if x <= tau[0]:
        return P[0], Q[0]
    if x >= tau[-1]:
        return P[-1], Q[-1]
    i = int(np.searchsorted(tau, x, side='right')) - 1
    s = (x - tau[i]) / (tau[i + 1] - tau[i])
    return P[i] + s * (P[i + 1] - P[i]), slerp(Q[i], Q[i + 1], s)


def endpoint_tracking(bag):
    """Measured endpoint pose against the endpoint reference (see the module docstring)."""
    bag.require(T.ENDPOINT_POSE, why='the measured endpoint pose')
    poses = bag.msgs(T.ENDPOINT_POSE)
    t = np.array([_stamp(m.header) for _, m in poses])
    p = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z] for _, m in poses])
    q = np.array([_quat_wxyz(m.pose.orientation) for _, m in poses])
    if bag.has(T.ENDPOINT_REFERENCE):
        refs = bag.msgs(T.ENDPOINT_REFERENCE)
        tr = np.array([_stamp(m.header) for _, m in refs])
        pr_all = np.array([[m.pose.position.x, m.pose.position.y, m.pose.position.z]
                           for _, m in refs])
        qr_all = np.array([_quat_wxyz(m.pose.orientation) for _, m in refs])
        keep = (t >= tr[0]) & (t <= tr[-1])
        idx = np.clip(np.searchsorted(tr, t[keep]), 0, tr.size - 1)   # reference at or after
        closer = (idx > 0) & (np.abs(tr[idx - 1] - t[keep]) < np.abs(tr[idx] - t[keep]))
        idx = np.where(closer, idx - 1, idx)
        t, p, q = t[keep], p[keep], q[keep]
        pr, qr, source = pr_all[idx], qr_all[idx], T.ENDPOINT_REFERENCE
    elif bag.has(T.ENDPOINT_TRAJECTORY):
        trajs = []
        for _, m in bag.msgs(T.ENDPOINT_TRAJECTORY):
            if not m.points or not m.points[0].transforms:
                continue
            tau = np.array([pt.time_from_start.sec + pt.time_from_start.nanosec * 1e-9
                            for pt in m.points])
            P = np.array([[pt.transforms[0].translation.x, pt.transforms[0].translation.y,
                           pt.transforms[0].translation.z] for pt in m.points])
            Q = np.array([_quat_wxyz(pt.transforms[0].rotation) for pt in m.points])
            trajs.append((_stamp(m.header), tau, P, Q))
        if not trajs:
            raise MissingData(f'{T.ENDPOINT_TRAJECTORY} holds no points')
        trajs.sort(key=lambda x: x[0])
        samples = [_sample_multidof(trajs, x) for x in t]
        pr = np.array([s[0] for s in samples])
        qr = np.array([s[1] for s in samples])
        source = T.ENDPOINT_TRAJECTORY
    else:
        raise MissingData(f'the bag has no messages on {T.ENDPOINT_REFERENCE} or '
                          f'{T.ENDPOINT_TRAJECTORY} (the endpoint reference)')
    return EndpointTracking(t=t, p=p, p_ref=pr, position_error=np.linalg.norm(pr - p, axis=1),
                            orientation_error=quat_angle(qr, q),
                            frame=poses[0][1].header.frame_id, source=source)


@dataclass(frozen=True)
class ForceTracking:
    """Measured force (N, (N, 3)) at ``t`` from ``source`` in ``frame``; the reference
    (held between its messages, (N, 3)) when one was recorded, else None."""

    t: np.ndarray
    force: np.ndarray
    source: str
    frame: str
    reference: np.ndarray = None
    note: str = ''


def _vec(v):
    return [v.x, v.y, v.z]


def force_tracking(bag):
    """The endpoint force against its reference: the endpoint controller's measured wrench
    (base frame, what the endpoint exerts) when recorded, else the wrist sensor's."""
    if bag.has(T.ENDPOINT_WRENCH):
        source = T.ENDPOINT_WRENCH
    elif bag.has(T.FORCE_TORQUE):
        source = T.FORCE_TORQUE
    else:
        raise MissingData(f'the bag has no messages on {T.ENDPOINT_WRENCH} or '
                          f'{T.FORCE_TORQUE} (a measured force)')
    msgs = bag.msgs(source)
    t = np.array([_stamp(m.header) for _, m in msgs])
    force = np.array([_vec(m.wrench.force) for _, m in msgs])
    frame = msgs[0][1].header.frame_id
    ref, note = None, ''
    if bag.has(T.WRENCH_REFERENCE):
        if source != T.ENDPOINT_WRENCH:
            note = (f'{T.WRENCH_REFERENCE} is not drawn: it is the force on the environment in '
                    f'the base frame, {source} the force on the tool in {frame}')
        else:
            refs = bag.msgs(T.WRENCH_REFERENCE)
            tr = np.array([tb for tb, _ in refs])     # in force from its arrival (bag time)
            fr = np.array([_vec(m.wrench.force) for _, m in refs])
            tb = np.array([tb for tb, _ in msgs])
            idx = np.searchsorted(tr, tb, side='right') - 1
            ref = np.where((idx >= 0)[:, None], fr[np.maximum(idx, 0)], np.nan)
    else:
        note = f'no force reference: the bag has no messages on {T.WRENCH_REFERENCE}'
    return ForceTracking(t=t, force=force, source=source, frame=frame, reference=ref,
                         note=note)


@dataclass(frozen=True)
class CommandsEfforts:
    """Joint commands (bag time ``t_cmd``, (M, n)) from ``command_topic`` and the measured
    efforts from /joint_states (``t_eff``, (N, n), N·m); either may be None."""

    t_cmd: np.ndarray
    commands: np.ndarray
    command_topic: str
    t_eff: np.ndarray
    efforts: np.ndarray
    names: tuple


def commands_and_efforts(bag):
    topic = next((c for c in T.COMMAND_TOPICS.values() if bag.has(c)), None)
    has_eff = bag.has(T.JOINT_STATES) and any(len(m.effort) for _, m in bag.msgs(T.JOINT_STATES))
    if topic is None and not has_eff:
        raise MissingData(f'the bag has no messages on {", ".join(T.COMMAND_TOPICS.values())} '
                          f'and no efforts in {T.JOINT_STATES}')
    t_cmd = cmd = t_eff = eff = None
    if topic is not None:
        rows = [(tb, np.asarray(m.data, float)) for tb, m in bag.msgs(topic)]
        width = max(r.size for _, r in rows)
        rows = [(tb, r) for tb, r in rows if r.size == width]
        t_cmd, cmd = np.array([r[0] for r in rows]), np.array([r[1] for r in rows])
    names = ()
    if has_eff:
        js = [m for _, m in bag.msgs(T.JOINT_STATES) if len(m.effort) == len(m.name)]
        names = tuple(js[0].name)
        t_eff = np.array([_stamp(m.header) for m in js])
        eff = np.array([np.asarray(m.effort, float) for m in js])
    return CommandsEfforts(t_cmd=t_cmd, commands=cmd, command_topic=topic, t_eff=t_eff,
                           efforts=eff, names=names)


# ---------------------------------------------------------------------------------------------
# vehicle
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class VehiclePath:
    """/odom positions (x, y) m at stamps ``t`` s, the last /plan and /route (K, 2) or None,
    the odometry speed u (m/s, base_link twist) and its heading psi (rad)."""

    t: np.ndarray
    xy: np.ndarray
    u: np.ndarray
    psi: np.ndarray
    plan: np.ndarray = None
    route: np.ndarray = None
    frame: str = ''


def _path_xy(msg):
    return np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses]).reshape(-1, 2)


def vehicle_path(bag):
    from robolab_ros.rotations import yaw_from_quat

    bag.require(T.ODOM, why='the path driven')
    odom = bag.msgs(T.ODOM)
    t = np.array([_stamp(m.header) for _, m in odom])
    xy = np.array([[m.pose.pose.position.x, m.pose.pose.position.y] for _, m in odom])
    u = np.array([m.twist.twist.linear.x for _, m in odom])
    psi = np.array([yaw_from_quat(_quat_wxyz(m.pose.pose.orientation)) for _, m in odom])
    plan = _path_xy(bag.msgs(T.PLAN)[-1][1]) if bag.has(T.PLAN) else None
    route = _path_xy(bag.msgs(T.ROUTE)[-1][1]) if bag.has(T.ROUTE) else None
    return VehiclePath(t=t, xy=xy, u=u, psi=psi, plan=plan, route=route,
                       frame=odom[0][1].header.frame_id)


@dataclass(frozen=True)
class LateralDiagnostics:
    """The lateral controller's per-tick diagnostics, one array per column label
    (``t``, ``y_e``, ``psi_e``, ``delta``, ``s``, ``speed_cmd``, ``u``, ``mode``, ...)."""

    columns: dict

    def __getitem__(self, key):
        return self.columns[key]


LATERAL_COLUMNS = ('t', 'y_e', 'psi_e', 'delta', 'kappa', 's', 'distance_to_end',
                   'speed_cmd', 'u', 'mode', 'y_e_front', 'y_m', 'odom_age', 'saturated')


def lateral_diagnostics(bag):
    bag.require(T.LATERAL_DIAGNOSTICS, why="the lateral controller's errors")
    msgs = bag.msgs(T.LATERAL_DIAGNOSTICS)
    dim = msgs[0][1].layout.dim
    labels = tuple(dim[0].label.split(',')) if dim and dim[0].label else LATERAL_COLUMNS
    rows = [np.asarray(m.data, float) for _, m in msgs if len(m.data) == len(labels)]
    if not rows:
        raise MissingData(f'{T.LATERAL_DIAGNOSTICS} has no message with {len(labels)} values')
    data = np.array(rows)
    return LateralDiagnostics(columns={k: data[:, i] for i, k in enumerate(labels)})


@dataclass(frozen=True)
class ControllerMode:
    """The lateral controller's mode string over bag time ``t`` (s); ``names`` in order of
    first appearance, ``index`` (N,) into them."""

    t: np.ndarray
    modes: tuple
    names: tuple
    index: np.ndarray


def controller_mode(bag):
    bag.require(T.LATERAL_MODE, why="the lateral controller's mode")
    msgs = bag.msgs(T.LATERAL_MODE)
    modes = tuple(m.data for _, m in msgs)
    names = tuple(dict.fromkeys(modes))
    return ControllerMode(t=np.array([tb for tb, _ in msgs]), modes=modes, names=names,
                          index=np.array([names.index(x) for x in modes]))


# ---------------------------------------------------------------------------------------------
# timing
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class TopicTiming:
    """Arrival times of one topic (bag time, s): the rate in ``window``-second bins
    (``bin_t`` bin centres, ``rate`` Hz) and the inter-arrival gaps ``dt`` (s)."""

    topic: str
    t: np.ndarray
    bin_t: np.ndarray
    rate: np.ndarray
    dt: np.ndarray

    @property
    def mean_rate(self):
        span = self.t[-1] - self.t[0]
        return (self.t.size - 1) / span if span > 0 else math.nan


def topic_timing(bag, window=1.0, min_messages=3):
    """:class:`TopicTiming` of every topic with at least ``min_messages`` messages, by name.

    Bins cover [first, last] arrival of the bag in steps of ``window``; a bin holds the
    arrivals t with lo <= t < hi (the last bin also its end), its rate is count / width.
    """
    out = {}
    t0 = bag.start
    ends = [v[-1] for v in bag.times.values() if v.size]
    t1 = max(ends) if ends else t0
    nb = max(1, int(math.ceil((t1 - t0) / window)))
    edges = t0 + window * np.arange(nb + 1)
    for topic in sorted(bag.times):
        t = bag.times[topic]
        if t.size < min_messages:
            continue
        counts = np.histogram(t, bins=edges)[0]
        widths = np.diff(edges)
        out[topic] = TopicTiming(topic=topic, t=t, bin_t=0.5 * (edges[:-1] + edges[1:]),
                                 rate=counts / widths, dt=np.diff(t))
    return out


@dataclass(frozen=True)
class NodeDiagnostics:
    """``/diagnostics`` of one node: stamps ``t`` (s) and each numeric key's values."""

    name: str
    t: np.ndarray
    values: dict
    levels: np.ndarray


def node_diagnostics(bag):
    """Per node (status name): its numeric key-values over time from ``/diagnostics``."""
    bag.require(T.DIAGNOSTICS, why="the nodes' rates, tick times and answered fraction")
    rows = {}
    for tb, arr in bag.msgs(T.DIAGNOSTICS):
        t = _stamp(arr.header) if (arr.header.stamp.sec or arr.header.stamp.nanosec) else tb
        for st in arr.status:
            r = rows.setdefault(st.name, {'t': [], 'level': [], 'values': []})
            r['t'].append(t)
            r['level'].append(int.from_bytes(st.level, 'little') if isinstance(st.level, bytes)
                              else int(st.level))
            kv = {}
            for v in st.values:
                try:
                    kv[v.key] = float(v.value)
                except ValueError:
                    pass
            r['values'].append(kv)
    out = {}
    for name, r in rows.items():
        keys = list(dict.fromkeys(k for kv in r['values'] for k in kv))
        vals = {k: np.array([kv.get(k, np.nan) for kv in r['values']]) for k in keys}
        out[name] = NodeDiagnostics(name=name, t=np.array(r['t']), values=vals,
                                    levels=np.array(r['level']))
    return out


# ---------------------------------------------------------------------------------------------
# summary
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Metric:
    """One row of the summary table."""

    group: str
    name: str
    value: float
    unit: str
    note: str = ''


def rms(x):
    x = np.asarray(x, float)
    return float(np.sqrt(np.mean(x * x))) if x.size else math.nan


def _step_rows(group, label, t, y, final, unit):
    """Overshoot and settling of one move (step_metrics, 2 % band of the move)."""
    from robolab_ros.control.lti import step_metrics

    if t.size < 3 or abs(final - y[0]) < 1e-9:
        return []
    m = step_metrics(t, y, final_value=final)
    rows = [Metric(group, f'{label} overshoot', m.overshoot_percent, '%')]
    rows.append(Metric(group, f'{label} settling time (2 %)',
                       m.settling_time if m.settling_time is not None else math.nan, 's',
                       m.reason))
    return rows


def joint_metrics(jt, min_move=0.01):
    """RMS / max tracking error, final error against the goal, and per moving joint the
    overshoot and settling time of the move from the last trajectory's start."""
    rows = [Metric('joints', 'RMS tracking error (all joints)', rms(jt.error), 'rad'),
            Metric('joints', 'max |tracking error|', float(np.max(np.abs(jt.error))), 'rad'),
            Metric('joints', 'final max |q - goal|', float(np.max(np.abs(jt.q[-1] - jt.goal))),
                   'rad')]
    t0 = jt.starts[-1]
    keep = jt.t >= t0
    for j, name in enumerate(jt.names):
        if abs(jt.goal[j] - jt.q[keep][0, j]) >= min_move and keep.sum() >= 3:
            rows += _step_rows('joints', name, jt.t[keep], jt.q[keep][:, j], jt.goal[j], 'rad')
    return rows


def endpoint_metrics(et):
    return [Metric('endpoint', 'RMS position error', rms(et.position_error), 'm'),
            Metric('endpoint', 'max position error', float(np.max(et.position_error)), 'm'),
            Metric('endpoint', 'max orientation error', float(np.max(et.orientation_error)),
                   'rad')]


def force_metrics(ft):
    if ft.reference is None:
        return []
    ok = np.all(np.isfinite(ft.reference), axis=1)
    if not ok.any():
        return []
    err = np.linalg.norm(ft.reference[ok] - ft.force[ok], axis=1)
    rows = [Metric('force', 'RMS force error', rms(err), 'N'),
            Metric('force', 'max force error', float(np.max(err)), 'N')]
    axis = int(np.argmax(np.abs(ft.reference[ok][-1])))
    rows += _step_rows('force', 'xyz'[axis], ft.t[ok], ft.force[ok][:, axis],
                       float(ft.reference[ok][-1, axis]), 'N')
    return rows


def lateral_metrics(ld, after=1.0):
    """RMS / max |y_e| and |psi_e| from ``after`` s after the car first moves (the demo's
    figure), the final distance to the end of the plan, and the modes in order."""
    t, u = ld['t'], ld['u']
    moving = np.flatnonzero(np.abs(u) > 0.05)
    keep = t >= (t[moving[0]] + after) if moving.size else np.ones(t.size, bool)
    note = f'from {after:g} s after the car starts moving'
    rows = [Metric('vehicle', 'RMS lateral error y_e', rms(ld['y_e'][keep]), 'm', note),
            Metric('vehicle', 'max |y_e|', float(np.max(np.abs(ld['y_e'][keep]))), 'm', note),
            Metric('vehicle', 'RMS heading error psi_e', rms(ld['psi_e'][keep]), 'rad', note),
            Metric('vehicle', 'max |psi_e|', float(np.max(np.abs(ld['psi_e'][keep]))), 'rad',
                   note)]
    if 'distance_to_end' in ld.columns:
        rows.append(Metric('vehicle', 'final distance to the end of /plan',
                           float(ld['distance_to_end'][-1]), 'm'))
    return rows


def summary_metrics(bag):
    """Every metric the bag's topics allow, as :class:`Metric` rows (missing parts skipped)."""
    rows = []
    for series, metrics in ((joint_tracking, joint_metrics),
                            (endpoint_tracking, endpoint_metrics),
                            (force_tracking, force_metrics),
                            (lateral_diagnostics, lateral_metrics)):
        try:
            rows += metrics(series(bag))
        except MissingData:
            pass
    return rows

"""The checks of ``robolab check-driver``: is what serves the plant's topics keeping the
contract (INTERFACES.md)? Pure functions over recorded samples, no rclpy.

``robolab_ros/ros/check_driver.py`` discovers the topics, records them for a window and calls
these; each returns a :class:`Result` -- ``PASS``, ``FAIL`` or ``SKIP``, the measured figure
and the reason -- so every check can be tested on synthetic data with a known fault.

What is held to what, and why the tolerances are what they are:

- **topics**: present with the contract's type, one publisher (two drivers, or a driver and
  a forgotten plant, would interleave their states); QoS *compatible* with the contract's
  other side: a best-effort publisher never matches the reliable subscribers of our
  controllers, a reliable subscriber never matches a best-effort publisher, a transient-local
  reader never matches a volatile writer (DDS request-vs-offered rules).
- **rate**: the median period of the message *stamps*, within +-5 % (:data:`RATE_TOLERANCE`)
  of the contract's rate. Stamps, not arrival: a loaded machine delays deliveries, not the
  driver's tick. The mean rate over the window (with the number of missing periods: a
  message lost on the way and a tick the driver skipped look the same from outside) and the
  arrival rate are figures, not criteria.
- **stamps**: strictly increasing; on the graph's clock: with ``/clock`` published, a stamp
  is within :data:`SIM_CLOCK_TOLERANCE_S` of the last ``/clock`` received before it (median
  over the window: the clock ticks at 100 Hz and deliveries jitter by tens of ms under
  load); without ``/clock``, within ``wall_tolerance`` of the wall clock at arrival.
- **joints**: names are joints of the URDF, the set and order are the configured ``joints``;
  positions inside the URDF limits (:data:`LIMIT_MARGIN_RAD`); velocities agree with the
  finite differences of the stamped positions (:data:`VELOCITY_ATOL`, :data:`VELOCITY_RTOL`);
  efforts present, finite and inside the URDF effort limits.
- **odometry**: ``header.frame_id`` / ``child_frame_id`` as the contract has them, the twist
  (in ``base_link``) agrees with the finite differences of the poses.
- **active** (the robot moves): a hold command moves nothing (:data:`STILL_RAD` over 1 s), bad
  commands are ignored while the driver keeps publishing, and after the command timeout
  plus one period the robot holds (or has braked).
"""

import math
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass
from typing import Optional

import numpy as np

PASS, FAIL, SKIP = 'PASS', 'FAIL', 'SKIP'

RATE_TOLERANCE = 0.05
# A sim-clock stamp may lead the last /clock by up to one clock period (10 ms at 100 Hz) and
# trail it by the delivery delay of a loaded machine (tens of ms); a stamp from another clock
# (the wall clock under sim time: ~1.7e9 s apart) is far outside.
SIM_CLOCK_TOLERANCE_S = 0.25
# Without /clock: stamps against the wall clock at arrival. Hosts synchronised by NTP/PTP
# agree to ms; delivery on a loaded 2-core machine takes up to ~0.1 s.
WALL_CLOCK_TOLERANCE_S = 0.25
# Position limits: the URDF limit is the hard stop; a servo holding a joint at it reads a
# few encoder counts past it.
LIMIT_MARGIN_RAD = 1e-3
# Velocity vs dq/dt: a 20-bit encoder (6e-6 rad) over a 2 ms period is 3e-3 rad/s of noise
# in dq/dt, and a driver that filters its velocity lags it by about a period (at 10 rad/s^2,
# 0.02 rad/s); 10 % of |v| more allows a filter of a few periods' time constant and still
# fails velocities in deg/s or rpm, or zeros while the joint moves.
VELOCITY_ATOL = 0.02
VELOCITY_RTOL = 0.1
VELOCITY_BAD_FRACTION = 0.01   # windows allowed outside (a late sample, a wrap)
# finite differences over this many sample intervals (20 ms at 500 Hz, 0.1 s at 100 Hz)
RATE_WINDOW = 10
# The command timeout counts from the driver's receipt of the last command, which the checker
# sees only through the stamps it has received: allow for the delivery of the last state and
# the last command on a loaded machine (28 ms measured here under a load average of 4).
LATENCY_ALLOWANCE_S = 0.05
# "moves nothing": 1 mrad (and 1 mm for a vehicle's position)
STILL_RAD = 1e-3


@dataclass(frozen=True)
class Result:
    """One check: ``name`` (``topic_key.what``), ``status`` PASS/FAIL/SKIP, the measured
    ``figure`` and the ``reason`` (what it was held to), ``value`` the main number if any."""

    name: str
    status: str
    figure: str
    reason: str
    value: Optional[float] = None

    def as_dict(self):
        d = asdict(self)
        if d['value'] is not None and not math.isfinite(d['value']):
            d['value'] = None        # JSON has no NaN/inf
        return d


def failed(results):
    """The names of the FAILed checks."""
    return [r.name for r in results if r.status == FAIL]


def format_results(results):
    """One line per check: ``STATUS name: figure (reason)``."""
    width = max((len(r.name) for r in results), default=0)
    return '\n'.join(f'{r.status:<4}  {r.name:<{width}}  {r.figure}'
                     + (f' -- {r.reason}' if r.reason else '') for r in results)


# -- the contract ----------------------------------------------------------------------------

@dataclass(frozen=True)
class TopicSpec:
    """One topic of the contract, seen from the driver: ``out`` it publishes, ``in`` it
    subscribes. ``reliability`` / ``durability`` are the contract's ('reliable' |
    'best_effort', 'volatile' | 'transient_local'); ``rate`` in Hz of graph time (None: not
    fixed); ``minimum_rate``: the rate is a lower bound (/clock: >= 100 Hz)."""

    key: str
    topic: str
    msg_type: str
    direction: str = 'out'
    reliability: str = 'reliable'
    durability: str = 'volatile'
    rate: Optional[float] = None
    minimum_rate: bool = False
    required: bool = True


GRAPHS = ('manipulator', 'vehicle', 'diff_drive')
PLANTS = {'manipulator': 'manipulator_plant', 'vehicle': 'vehicle_plant',
          'diff_drive': 'diff_drive_plant'}
COMMAND_TOPICS = {
    'position': '/forward_position_controller/commands',
    'velocity': '/forward_velocity_controller/commands',
    'effort': '/forward_effort_controller/commands',
}
JOINT_STATE = 'sensor_msgs/msg/JointState'
ODOMETRY = 'nav_msgs/msg/Odometry'
TWIST_STAMPED = 'geometry_msgs/msg/TwistStamped'
CLOCK_RATE_MIN = 100.0


def contract(graph, params):
    """The topics of ``graph``'s plant side, from the plant's resolved parameters
    (``publish_rate`` / ``odom_rate``, ``command_interface``): [TopicSpec]."""
    clock = TopicSpec('clock', '/clock', 'rosgraph_msgs/msg/Clock', reliability='best_effort',
                      rate=CLOCK_RATE_MIN, minimum_rate=True, required=False)
    if graph == 'manipulator':
        return [
            TopicSpec('joint_states', '/joint_states', JOINT_STATE,
                      rate=float(params['publish_rate'])),
            clock,
            TopicSpec('wrench', '/force_torque_sensor_broadcaster/wrench',
                      'geometry_msgs/msg/WrenchStamped', required=False),
            TopicSpec('commands', COMMAND_TOPICS[params['command_interface']],
                      'std_msgs/msg/Float64MultiArray', direction='in'),
        ]
    rate = float(params['odom_rate'])
    specs = [TopicSpec('odom', '/odom', ODOMETRY, rate=rate),
             TopicSpec('vehicle_joint_states', '/vehicle/joint_states', JOINT_STATE,
                       rate=rate), clock]
    if graph == 'vehicle':
        specs.append(TopicSpec('reference', '/bicycle_steering_controller/reference',
                               TWIST_STAMPED, direction='in', reliability='best_effort'))
    elif graph == 'diff_drive':
        specs.append(TopicSpec('cmd_vel', '/diff_drive_controller/cmd_vel', TWIST_STAMPED,
                               direction='in'))
    else:
        raise ValueError(f'graph {graph!r}: expected one of {", ".join(GRAPHS)}')
    return specs


@dataclass(frozen=True)
class Endpoint:
    """A publisher or subscription on a topic: its node, type and QoS (lower-case policy
    names, as :class:`TopicSpec`)."""

    node: str
    msg_type: str
    reliability: str
    durability: str


def check_present(spec, endpoints):
    """``key.present``: the driver publishes (``out``) or subscribes to (``in``) the topic,
    with the contract's type; one publisher of an ``out`` topic."""
    name = f'{spec.key}.present'
    role = 'publisher' if spec.direction == 'out' else 'subscription'
    if not endpoints:
        if spec.required:
            verb = 'publish' if spec.direction == 'out' else 'subscribe to'
            return Result(name, FAIL, f'no {role} on {spec.topic}',
                          f'the contract has the driver {verb} {spec.topic} ({spec.msg_type})',
                          0)
        return Result(name, SKIP, f'no {role} on {spec.topic}',
                      'optional for a driver (absent: its checks are skipped)', 0)
    wrong = [e for e in endpoints if e.msg_type != spec.msg_type]
    who = ', '.join(sorted({e.node for e in endpoints}))
    if wrong:
        return Result(name, FAIL, f'{spec.topic} has type {wrong[0].msg_type} ({wrong[0].node})',
                      f'expected {spec.msg_type}', len(endpoints))
    if spec.direction == 'out' and len(endpoints) > 1:
        return Result(name, FAIL, f'{len(endpoints)} publishers on {spec.topic} ({who})',
                      'expected one: a subscriber would mix their messages', len(endpoints))
    return Result(name, PASS, f'{spec.topic} {spec.msg_type}, {len(endpoints)} {role}'
                  f'{"s" if len(endpoints) > 1 else ""} ({who})', '', len(endpoints))


def check_qos(spec, endpoints):
    """``key.qos``: every endpoint's QoS is compatible with the contract's other side
    (requested-vs-offered: reliable > best effort, transient local > volatile)."""
    name = f'{spec.key}.qos'
    if not endpoints:
        return Result(name, SKIP, 'no endpoint', 'nothing to check')
    strength = {'best_effort': 0, 'reliable': 1, 'volatile': 0, 'transient_local': 1}
    bad, notes = [], []
    for e in endpoints:
        for policy, want, got in (('reliability', spec.reliability, e.reliability),
                                  ('durability', spec.durability, e.durability)):
            if got not in strength:
                bad.append(f'{e.node} {policy} {got}')
                continue
            if spec.direction == 'out' and strength[got] < strength[want]:
                bad.append(f'{e.node} offers {got}; the contract\'s subscribers request {want} '
                           f'and never match it')
            elif spec.direction == 'in' and strength[got] > strength[want]:
                bad.append(f'{e.node} requests {got}; a contract publisher offers {want} and '
                           f'never matches it')
            elif got != want:
                notes.append(f'{e.node} {got} (compatible with {want}'
                             + ('; may drop commands under load)' if spec.direction == 'in'
                                else ')'))
    figure = '; '.join(f'{e.node}: {e.reliability}, {e.durability}' for e in endpoints)
    if bad:
        return Result(name, FAIL, figure, '; '.join(bad))
    return Result(name, PASS, figure, '; '.join(notes) or
                  f'contract: {spec.reliability}, {spec.durability}')


# -- stamps and rates ------------------------------------------------------------------------

def check_rate(key, stamps, nominal, arrivals=None, tolerance=RATE_TOLERANCE, minimum=False):
    """``key.rate``: 1 / median period of the stamps (s) within ``tolerance`` of ``nominal``
    (Hz), or at least ``nominal`` (1 - tolerance) with ``minimum``; the mean rate over the
    window, the missing periods and the arrival rate (``arrivals``, wall s) are figures."""
    name = f'{key}.rate'
    t = np.asarray(stamps, dtype=float)
    if t.size < 3:
        return Result(name, FAIL, f'{t.size} messages in the window',
                      f'expected {nominal:g} Hz', 0.0)
    dt = np.diff(t)
    dt = dt[dt > 0]
    if dt.size == 0:
        return Result(name, FAIL, 'no two distinct stamps', f'expected {nominal:g} Hz', 0.0)
    period = float(np.median(dt))
    rate = 1.0 / period
    span = float(t[-1] - t[0])
    missing = int(np.sum(np.maximum(np.round(dt / period) - 1, 0)))
    figure = (f'{rate:.1f} Hz on stamps (median period {period * 1e3:.3f} ms; mean '
              f'{(t.size - 1) / span if span > 0 else float("nan"):.1f} Hz over {span:.2f} s, '
              f'{missing} missing periods)')
    if arrivals is not None and len(arrivals) >= 2:
        a = np.asarray(arrivals, dtype=float)
        if a[-1] > a[0]:
            figure += f', {(a.size - 1) / (a[-1] - a[0]):.1f} Hz on arrival'
    error = rate / nominal - 1.0
    if minimum:
        ok = error >= -tolerance
        reason = f'contract: at least {nominal:g} Hz'
    else:
        ok = abs(error) <= tolerance
        reason = f'contract: {nominal:g} Hz +-{tolerance:.0%}'
    if not ok:
        reason = f'{abs(error):.1%} {"below" if error < 0 else "above"} {nominal:g} Hz; ' + reason
    return Result(name, PASS if ok else FAIL, figure, reason, rate)


def check_monotonic(key, stamps):
    """``key.stamps``: strictly increasing stamps."""
    name = f'{key}.stamps'
    t = np.asarray(stamps, dtype=float)
    if t.size < 2:
        return Result(name, SKIP, f'{t.size} messages', 'nothing to compare')
    dt = np.diff(t)
    bad = int(np.sum(dt <= 0))
    figure = f'{bad} of {dt.size} steps not increasing'
    if bad:
        k = int(np.argmin(dt))
        return Result(name, FAIL, figure + f' (worst {dt[k] * 1e3:.3f} ms at {t[k]:.6f} s)',
                      'stamps must strictly increase', bad)
    return Result(name, PASS, figure + f' (smallest step {dt.min() * 1e3:.3f} ms)',
                  'strictly increasing', 0)


def check_clock(key, stamps, arrivals, clock_values=None, clock_arrivals=None,
                wall_tolerance=WALL_CLOCK_TOLERANCE_S):
    """``key.clock``: stamps on the graph's clock. With ``/clock`` samples (values in s of
    sim time, received at wall times ``clock_arrivals``) each stamp is compared with the last
    clock received before it arrived; without, with its wall arrival time. The median
    offset must lie within the tolerance."""
    name = f'{key}.clock'
    t = np.asarray(stamps, dtype=float)
    a = np.asarray(arrivals, dtype=float)
    if t.size == 0:
        return Result(name, SKIP, 'no messages', 'nothing to compare')
    if clock_values is not None and len(clock_values) > 0:
        cv = np.asarray(clock_values, dtype=float)
        ca = np.asarray(clock_arrivals, dtype=float)
        j = np.searchsorted(ca, a, side='right') - 1
        use = j >= 0
        if not np.any(use):
            return Result(name, SKIP, 'no /clock before the messages', 'nothing to compare')
        off = t[use] - cv[j[use]]
        what, tol = 'stamp - last /clock', SIM_CLOCK_TOLERANCE_S
        clock = f'sim time (/clock at {cv[-1]:.3f} s)'
    else:
        off = t - a
        what, tol = 'stamp - wall clock at arrival', wall_tolerance
        clock = 'wall time (no /clock)'
    med = float(np.median(off))
    figure = (f'{what}: median {med * 1e3:.1f} ms, range [{off.min() * 1e3:.1f}, '
              f'{off.max() * 1e3:.1f}] ms over {off.size} messages')
    reason = f'graph clock: {clock}; within +-{tol * 1e3:.0f} ms'
    if abs(med) > tol:
        return Result(name, FAIL, figure, f'stamps are not on the graph clock; {reason}', med)
    return Result(name, PASS, figure, reason, med)


# -- joints ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class JointLimits:
    """A movable joint of a URDF: type and limits (inf where the URDF has none)."""

    type: str
    lower: float = -math.inf
    upper: float = math.inf
    velocity: float = math.inf
    effort: float = math.inf


def urdf_joints(path):
    """{name: JointLimits} of the movable joints of the URDF file ``path`` (continuous
    joints have no position limits, as the URDF spec says)."""
    root = ET.parse(path).getroot()
    out = {}
    for j in root.findall('joint'):
        kind = j.get('type', '')
        if kind in ('fixed', 'floating', 'planar'):
            continue
        lim = j.find('limit')

        def get(attr, default):
            v = lim.get(attr) if lim is not None else None
            return float(v) if v is not None else default
        velocity, effort = get('velocity', math.inf), get('effort', math.inf)
        if kind == 'continuous':
            out[j.get('name')] = JointLimits(kind, velocity=velocity or math.inf,
                                             effort=effort or math.inf)
        else:
            out[j.get('name')] = JointLimits(kind, get('lower', -math.inf),
                                             get('upper', math.inf), velocity or math.inf,
                                             effort or math.inf)
    return out


def check_joint_names(key, names_seen, expected, urdf, urdf_name='the URDF'):
    """``key.names``: one set of names in every message, each a movable joint of the URDF,
    the same set as ``expected`` (the configured ``joints``; None: any joints of the URDF)."""
    name = f'{key}.names'
    distinct = list(dict.fromkeys(tuple(n) for n in names_seen))
    if not distinct:
        return Result(name, SKIP, 'no messages', 'nothing to check')
    if len(distinct) > 1:
        return Result(name, FAIL, f'{len(distinct)} different name lists, e.g. '
                      f'{list(distinct[0])} and {list(distinct[1])}',
                      'every message names the same joints')
    names = distinct[0]
    problems = []
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        problems.append(f'repeated {dupes}')
    not_urdf = [n for n in names if n not in urdf]
    if not_urdf:
        problems.append(f'{not_urdf} are not movable joints of {urdf_name}')
    if expected is not None:
        missing = [n for n in expected if n not in names]
        extra = [n for n in names if n not in expected]
        if missing:
            problems.append(f'missing {missing}')
        if extra:
            problems.append(f'not configured {extra}')
    figure = f'{len(names)} names: {", ".join(names)}'
    if problems:
        return Result(name, FAIL, figure, '; '.join(problems), len(names))
    return Result(name, PASS, figure, f'joints of {urdf_name}' +
                  (', as configured' if expected is not None else ''), len(names))


def check_joint_order(key, names, expected):
    """``key.order``: the names in the configured ``joints`` order (commands are in that
    order: a controller that trusts it drives the wrong joints otherwise)."""
    name = f'{key}.order'
    names = tuple(names)
    if sorted(names) != sorted(expected):
        return Result(name, SKIP, 'names differ from the configured joints',
                      'see the names check')
    if names == tuple(expected):
        return Result(name, PASS, 'as configured', f'joints: {", ".join(expected)}')
    k = next(i for i, (a, b) in enumerate(zip(names, expected)) if a != b)
    return Result(name, FAIL, f'position {k} is {names[k]}, expected {expected[k]}',
                  f'order {list(names)}; contract: the configured joints order '
                  f'{list(expected)}')


def check_arrays(key, lengths, n, finite):
    """``key.arrays``: position and velocity one per name in every message, all finite.
    ``lengths`` [(len(position), len(velocity))], ``finite`` [bool] per message."""
    name = f'{key}.arrays'
    if not lengths:
        return Result(name, SKIP, 'no messages', 'nothing to check')
    wrong = [i for i, (p, v) in enumerate(lengths) if p != n or v != n]
    bad = [i for i, f in enumerate(finite) if not f]
    figure = f'{len(lengths)} messages, {len(wrong)} with wrong lengths, {len(bad)} non-finite'
    if wrong:
        p, v = lengths[wrong[0]]
        return Result(name, FAIL, figure, f'message {wrong[0]}: {p} positions, {v} velocities '
                      f'for {n} names', len(wrong))
    if bad:
        return Result(name, FAIL, figure, f'message {bad[0]} holds NaN/inf', len(bad))
    return Result(name, PASS, figure, f'{n} positions and velocities, finite', 0)


def check_position_limits(key, names, q, limits, margin=LIMIT_MARGIN_RAD):
    """``key.limits``: every position inside the URDF limits (+ ``margin``); ``q`` (N, n) in
    ``names`` order, ``limits`` {name: JointLimits}."""
    name = f'{key}.limits'
    q = np.asarray(q, dtype=float)
    if q.size == 0:
        return Result(name, SKIP, 'no positions', 'nothing to check')
    lower = np.array([limits[n].lower for n in names])
    upper = np.array([limits[n].upper for n in names])
    below = np.nanmax(lower - q, axis=0)
    above = np.nanmax(q - upper, axis=0)
    worst = np.maximum(below, above)
    k = int(np.argmax(worst))
    limited = int(np.sum(np.isfinite(lower) | np.isfinite(upper)))
    if worst[k] > margin:
        side = 'below' if below[k] >= above[k] else 'above'
        bound = lower[k] if side == 'below' else upper[k]
        return Result(name, FAIL, f'{names[k]} {worst[k]:.4f} rad {side} its limit {bound:g}',
                      f'URDF limits + {margin:g} rad', float(worst[k]))
    closest = float(np.min(np.minimum(np.nanmin(q - lower, axis=0),
                                      np.nanmin(upper - q, axis=0))))
    return Result(name, PASS, f'{limited} limited joints, closest to a limit: {closest:.3f} rad',
                  'inside the URDF limits', closest)


def check_velocity_consistency(key, names, t, q, v, continuous=(), atol=VELOCITY_ATOL,
                               rtol=VELOCITY_RTOL, bad_fraction=VELOCITY_BAD_FRACTION):
    """``key.velocity``: the reported velocities agree with the finite differences of the
    stamped positions: |dq/dt - v| <= atol + rtol |v| on all but ``bad_fraction`` of the
    windows of :data:`RATE_WINDOW` intervals (:func:`_rate_excess`).
    Joints in ``continuous`` are unwrapped first."""
    name = f'{key}.velocity'
    t = np.asarray(t, dtype=float)
    q = np.array(q, dtype=float)
    v = np.asarray(v, dtype=float)
    if t.size < 3:
        return Result(name, SKIP, f'{t.size} samples', 'need at least 3')
    for j, n in enumerate(names):
        if n in continuous:
            q[:, j] = np.unwrap(q[:, j])
    fd, excess, vm = _rate_excess(t, q, v, atol, rtol)
    out = np.any(excess > 0, axis=1)
    frac = float(np.mean(out)) if out.size else 0.0
    err = np.abs(fd - vm)
    k, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
    figure = (f'{np.mean(out) * 100:.2f} % of {out.size} windows outside; worst {names[j]}: '
              f'dq/dt {fd[k, j]:.4f} vs v {vm[k, j]:.4f} rad/s; p99 error '
              f'{np.percentile(err, 99):.4f} rad/s; max |v| {np.abs(v).max():.3f} rad/s')
    reason = f'|dq/dt - v| <= {atol:g} rad/s + {rtol:.0%} |v| on {1 - bad_fraction:.0%}'
    if frac > bad_fraction:
        return Result(name, FAIL, figure, reason, frac)
    return Result(name, PASS, figure, reason, frac)


def _rate_excess(t, q, v, atol, rtol, window=RATE_WINDOW):
    """Finite differences of ``q`` over ``window`` sample intervals against the reported
    rates ``v``: (dq/dt (M, m), excess (M, m) (> 0: outside atol + rtol |v|), the reference
    rate). Over each window the displacement is held to the integral of ``v``, in whichever
    of two conventions a driver uses fits better: ``v`` the instantaneous rate at each sample
    (the trapezoid over the samples is exact for a constant acceleration; a simulator's
    state), or the mean rate over the period ending at the sample (diff_drive_controller's
    encoder odometry; then the sum is exact). A window of several periods averages out
    stamp jitter: a wall-clock driver stamps a sample up to a period away from when its
    position was read, which over one period alone can be a 100 % error."""
    t = np.asarray(t, dtype=float)
    dt = np.diff(t)
    m = max(1, min(window, dt.size))
    cum_mid = np.concatenate([np.zeros((1, v.shape[1])),
                              np.cumsum(0.5 * (v[1:] + v[:-1]) * dt[:, None], axis=0)])
    cum_end = np.concatenate([np.zeros((1, v.shape[1])), np.cumsum(v[1:] * dt[:, None], axis=0)])
    span = t[m:] - t[:-m]
    ok = span > 0
    span = span[ok, None]
    fd = (q[m:] - q[:-m])[ok] / span
    mid = (cum_mid[m:] - cum_mid[:-m])[ok] / span
    end = (cum_end[m:] - cum_end[:-m])[ok] / span
    ex_mid = np.abs(fd - mid) - rtol * np.abs(mid) - atol
    ex_end = np.abs(fd - end) - rtol * np.abs(end) - atol
    use_end = ex_end < ex_mid
    return fd, np.where(use_end, ex_end, ex_mid), np.where(use_end, end, mid)


def check_efforts(key, names, lengths, effort, limits):
    """``key.efforts``: one effort per joint in every message, finite, inside the URDF effort
    limits. ``lengths`` [len(effort)] per message, ``effort`` (N, n) of the full ones."""
    name = f'{key}.efforts'
    n = len(names)
    if not lengths:
        return Result(name, SKIP, 'no messages', 'nothing to check')
    wrong = sum(1 for m in lengths if m != n)
    if wrong:
        return Result(name, FAIL, f'{wrong} of {len(lengths)} messages without {n} efforts '
                      f'(e.g. {next(m for m in lengths if m != n)})',
                      'contract: effort N m, one per joint', wrong)
    e = np.asarray(effort, dtype=float)
    if not np.all(np.isfinite(e)):
        return Result(name, FAIL, 'NaN/inf efforts', 'efforts must be finite')
    lim = np.array([limits[m].effort if m in limits else math.inf for m in names])
    over = np.max(np.abs(e), axis=0) - lim
    k = int(np.argmax(over))
    peak = float(np.max(np.abs(e)))
    if over[k] > 1e-6 * max(1.0, lim[k]):
        return Result(name, FAIL, f'{names[k]}: |effort| {np.max(np.abs(e[:, k])):.3f} > '
                      f'URDF limit {lim[k]:g}', 'inside the URDF effort limits', peak)
    return Result(name, PASS, f'{len(lengths)} messages, max |effort| {peak:.3f}',
                  'present, finite, inside the URDF effort limits', peak)


# -- odometry --------------------------------------------------------------------------------

def check_odom_frames(key, frames, frame_id='odom', child_frame_id='base_link'):
    """``key.frames``: ``header.frame_id`` and ``child_frame_id`` of every message;
    ``frames`` [(frame_id, child_frame_id)]."""
    name = f'{key}.frames'
    if not frames:
        return Result(name, SKIP, 'no messages', 'nothing to check')
    seen = sorted(set(frames))
    figure = ', '.join(f'{f!r} -> {c!r}' for f, c in seen)
    if seen != [(frame_id, child_frame_id)]:
        return Result(name, FAIL, figure, f'contract: pose of {child_frame_id!r} in '
                      f'{frame_id!r}, twist in {child_frame_id!r}')
    return Result(name, PASS, figure, 'pose in odom, twist in base_link')


def check_odom_twist(key, t, x, y, yaw, vx, vy, wz, atol=VELOCITY_ATOL, rtol=VELOCITY_RTOL,
                     bad_fraction=VELOCITY_BAD_FRACTION):
    """``key.twist``: the twist (in ``base_link``) agrees with the finite differences of the
    poses: the linear twist turned into odom at each sample's heading and the yaw rate,
    integrated over windows of :data:`RATE_WINDOW` intervals, against the change of the
    pose (:func:`_rate_excess`), compared in base_link at the window's start heading;
    tolerances as :func:`check_velocity_consistency` (m/s and rad/s)."""
    name = f'{key}.twist'
    t = np.asarray(t, dtype=float)
    if t.size < 3:
        return Result(name, SKIP, f'{t.size} samples', 'need at least 3')
    x, y, vx, vy, wz = (np.asarray(a, dtype=float) for a in (x, y, vx, vy, wz))
    yaw = np.unwrap(np.asarray(yaw, dtype=float))
    # the twist turned into odom at each sample's heading, then held to the poses there
    c, s = np.cos(yaw), np.sin(yaw)
    world = np.column_stack([c * vx - s * vy, s * vx + c * vy, wz])
    fd_w, excess_w, ref_w = _rate_excess(t, np.column_stack([x, y, yaw]), world, atol, rtol)
    # figures and the verdict in base_link, at the heading of each window's start
    k = np.arange(fd_w.shape[0])
    c0, s0 = c[k], s[k]

    def body(a):
        return np.column_stack([c0 * a[:, 0] + s0 * a[:, 1], -s0 * a[:, 0] + c0 * a[:, 1],
                                a[:, 2]])
    fd, mean = body(fd_w), body(ref_w)
    excess = np.abs(fd - mean) - rtol * np.abs(mean) - atol
    out = np.any(excess > 0, axis=1)
    frac = float(np.mean(out))
    k, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
    label = ('linear.x', 'linear.y', 'angular.z')[j]
    figure = (f'{frac * 100:.2f} % of {out.size} windows outside; worst {label}: from poses '
              f'{fd[k, j]:.4f} vs twist {mean[k, j]:.4f}; max speed {np.hypot(vx, vy).max():.3f}'
              f' m/s, max |yaw rate| {np.abs(wz).max():.3f} rad/s')
    reason = (f'|d(pose)/dt - twist| <= {atol:g} + {rtol:.0%} |twist| on '
              f'{1 - bad_fraction:.0%}')
    return Result(name, FAIL if frac > bad_fraction else PASS, figure, reason, frac)


# -- active checks ---------------------------------------------------------------------------

def check_still(name, arrivals, stamps, q, w0, w1, q_ref=None, tol=STILL_RAD, period=None,
                what='hold command', columns=None, units='rad'):
    """``name``: the robot did not move from ``q_ref`` (default: its first sample) by ``tol``
    or more (per column; rad, or m for a position) in the messages that arrived in the wall
    window [w0, w1]; with ``period`` (s) the driver also kept publishing: a message arrived
    after w1 and the stamps from w0 on have no gap longer than :func:`stall_limit`."""
    a = np.asarray(arrivals, dtype=float)
    t = np.asarray(stamps, dtype=float)
    q = np.asarray(q, dtype=float)
    sel = (a >= w0) & (a <= w1)
    n = int(np.sum(sel))
    span = w1 - w0
    if period is not None:
        later = a >= w0
        gaps = np.diff(t[later])
        gap = float(gaps.max()) if gaps.size else 0.0
        if not np.any(a > w1) or gap > stall_limit(period):
            return Result(name, FAIL, f'{n} messages in {span:.2f} s, {int(np.sum(a > w1))} '
                          f'after it, longest stamp gap {gap * 1e3:.1f} ms',
                          f'the driver keeps publishing during a {what} (no gap over '
                          f'{stall_limit(period) * 1e3:.0f} ms)', n)
    if n == 0:
        return Result(name, FAIL, f'no messages in {span:.2f} s', f'during a {what}', 0)
    dev = np.abs(q[sel] - (q[sel][0] if q_ref is None else np.asarray(q_ref, dtype=float)))
    if not np.all(np.isfinite(dev)):
        return Result(name, FAIL, 'NaN/inf positions', f'during a {what}')
    j, moved, ratio = _worst(dev, tol)
    col, unit = _column(j, columns, units)
    figure = f'{col} moved {moved * 1e3:.3f} m{unit} over {span:.2f} s, {n} messages'
    reason = f'{what}: < {np.broadcast_to(tol, dev.shape[1:])[j] * 1e3:g} m{unit}'
    return Result(name, FAIL if ratio >= 1.0 else PASS, figure, reason, moved)


def stall_limit(period):
    """The longest stamp gap (s) that still counts as "keeps publishing": 0.5 s or ten
    periods. A crashed or stalled driver exceeds it; a loaded machine that delays or drops a
    few messages on the way does not (a simulated plant slows its sim time instead)."""
    return max(0.5, 10.0 * period)


def stop_time(t, q, t_from, tol=STILL_RAD, min_rest=0.2):
    """Graph time after ``t_from`` from which the robot stays within ``tol`` of where it is
    (per column) to the end of the record, at least ``min_rest`` s, or None."""
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    tol = np.asarray(tol, dtype=float)
    after = t >= t_from
    if not np.any(after):
        return None
    tt, qq = t[after], q[after]
    hi = np.maximum.accumulate(qq[::-1], axis=0)[::-1]
    lo = np.minimum.accumulate(qq[::-1], axis=0)[::-1]
    still = np.all((hi - qq < tol) & (qq - lo < tol), axis=1)
    # the first index from which every later index is still too
    tail = np.logical_and.accumulate(still[::-1])[::-1] & (tt <= tt[-1] - min_rest)
    return float(tt[np.argmax(tail)]) if np.any(tail) else None


def check_timeout_hold(name, t, q, t_last, timeout, period, window=0.5, settle=0.0,
                       tol=STILL_RAD, action='holds', columns=None, units='rad',
                       latency=LATENCY_ALLOWANCE_S):
    """``name``: after the last command at graph time ``t_last`` the robot stops moving
    within ``timeout`` + one ``period`` (+ ``settle``, a braking allowance, + ``latency``,
    :data:`LATENCY_ALLOWANCE_S`): over ``window`` s from then it moves less than ``tol``
    (per column). The time it actually came to rest is the figure."""
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    deadline = t_last + timeout + period + settle + latency
    sel = (t >= deadline) & (t <= deadline + window)
    stopped = stop_time(t, q, t_last, tol)
    rest = ('never came to rest' if stopped is None
            else f'at rest {stopped - t_last:.3f} s after the last command')
    if not np.any(sel):
        return Result(name, FAIL, f'no messages in [{deadline:.3f}, {deadline + window:.3f}] s '
                      f'of graph time; {rest}', f'the driver {action} after the timeout')
    dev = np.abs(q[sel] - q[sel][0])
    j, moved, ratio = _worst(dev, tol)
    col, unit = _column(j, columns, units)
    figure = (f'{rest}; {col} moved {moved * 1e3:.3f} m{unit} in the {window:g} s from '
              f'timeout {timeout:g} s + period {period * 1e3:.1f} ms'
              + (f' + {settle:g} s' if settle else '') + f' + {latency * 1e3:.0f} ms')
    reason = (f'{action} within timeout + one period: < '
              f'{np.broadcast_to(tol, dev.shape[1:])[j] * 1e3:g} m{unit} after')
    return Result(name, FAIL if ratio >= 1.0 else PASS, figure, reason, moved)


def _column(j, columns, units):
    """(name, unit) of column ``j``: ``columns`` names, ``units`` one unit or one per column."""
    name = columns[j] if columns is not None else f'column {j}'
    return name, units if isinstance(units, str) else units[j]


def _worst(dev, tol):
    """(column, its largest deviation, that over its tolerance) of deviations ``dev``
    (N, m) against ``tol`` (scalar or (m,))."""
    ratio = np.max(dev / np.broadcast_to(np.asarray(tol, dtype=float), dev.shape[1:]), axis=0)
    j = int(np.argmax(ratio))
    return j, float(np.max(dev[:, j])), float(ratio[j])

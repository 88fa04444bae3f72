"""Start a graph's nodes as separate OS processes and supervise them.

Behaviour (INTERFACES.md, "Launcher behaviour"):

- one process (and process group) per node, started with the merged parameters file,
  ``use_sim_time``, the chosen ``ROS_DOMAIN_ID`` and ``OPENBLAS_NUM_THREADS=1``;
- prints ``started NODE pid=PID`` per node, prefixes every output line with ``[NODE]``;
- a node that exits unexpectedly is reported in one line, ``NODE exited with code N (pid
  PID, what the code means) after T s; what it means for the graph; respawning or not``; the
  rest keep running, or with ``--exit-on-failure`` the graph stops and the launcher exits 1;
- respawn (as ros2 launch's ``respawn=True, respawn_delay=S``): the nodes named in the
  config's ``robolab_launcher`` section or by ``--respawn`` are started again ``respawn_delay``
  s after an unexpected exit, with a new ``started NODE pid=PID`` line; a node whose runs
  keep ending within 60 s is restarted at most 5 times in a row, the delay doubling each
  time; nothing is respawned while the launcher stops; a plant is never respawned
  (:func:`robolab_ros.launch.graph.respawn_policy`);
- Ctrl-C / SIGTERM stop every process within 5 s (SIGINT, then SIGTERM, then SIGKILL, to
  each process group); ``--duration S`` ends the run after S seconds of graph time;
- at the end one ``summary:`` line counts the nodes, their exits during the run, restarts
  per node and the exit code.

Exit code: 0 after a clean run; 1 when ``--exit-on-failure`` stopped the graph; 3 when a node
exited with a non-zero code during the run (the others kept running; also when it was
respawned: the run had a death, the summary line says it came back); 2 for bad arguments.
"""

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

from robolab_ros.launch.graph import (LaunchError, config_dir, load_config,
                                      load_launch_settings, node_module, parameter_table,
                                      params_file_text, parse_set, resolve_parameters,
                                      respawn_policy)
from robolab_ros.ros.conversions import seconds
from robolab_ros.ros.diagnostics import summary_line
from robolab_ros.ros.topics import JOINT_STATES

STOP_SIGINT_WAIT_S = 2.5
STOP_SIGTERM_WAIT_S = 1.5
RECORDER_READY_TIMEOUT_S = 20.0
DRIVER_READY_TIMEOUT_S = 20.0   # --plant none: wall s to wait for the driver and the nodes
RECORDER_NODE_PREFIX = 'robolab_bag_recorder_'   # robolab_ros/bag/recorder.py: + its pid


def _node_list(text):
    names = [n.strip() for n in text.split(',') if n.strip()]
    if not names:
        raise argparse.ArgumentTypeError(f'{text!r}: expected NODE[,NODE...]')
    return names


def build_parser(prog):
    p = argparse.ArgumentParser(prog=prog, description='Start the graph as separate processes.')
    p.add_argument('--config', help='parameters file (default: config/GRAPH.yaml)')
    p.add_argument('--set', action='append', default=[], metavar='NODE.PARAM=VALUE',
                   help='override one parameter (repeatable)')
    p.add_argument('--plant', choices=('sim', 'mock', 'none'), default='sim',
                   help="'mock' puts an ideal integrator of the commands (no physics) where "
                        "the plant stands; 'none' leaves the plant out so a real driver can "
                        "serve its topics")
    split = p.add_mutually_exclusive_group()
    split.add_argument('--only', metavar='NODE,...', type=_node_list,
                       help='start only these nodes of the graph (the rest runs on another '
                            'host, on the same ROS domain: README "Running on several machines")')
    split.add_argument('--without', metavar='NODE,...', type=_node_list,
                       help='start every node of the graph but these')
    p.add_argument('--record', metavar='BAG', help='record the graph\'s topics to this bag')
    p.add_argument('--duration', type=float, metavar='S',
                   help='end the run after S seconds of graph time')
    p.add_argument('--domain-id', type=int, metavar='N', help='ROS_DOMAIN_ID (wins over env)')
    p.add_argument('--use-sim-time', choices=('auto', 'true', 'false'), default='auto',
                   help="'auto': true with the sim or mock plant, false with --plant none")
    p.add_argument('--exit-on-failure', action='store_true',
                   help='stop the whole graph and exit 1 when a node exits unexpectedly '
                        '(a respawned node only once it is not restarted any more)')
    p.add_argument('--respawn', metavar='NODE,...', type=_node_list,
                   help='start these nodes again after an unexpected exit (as ros2 launch\'s '
                        'respawn=True; also per node in the config\'s robolab_launcher '
                        'section); never a plant')
    p.add_argument('--respawn-delay', type=float, metavar='S',
                   help='seconds between the exit and the restart of every respawned node '
                        '(default 1, or the config\'s respawn_delay)')
    return p


_SIGNAL_MEANING = {
    signal.SIGKILL: 'killed by SIGKILL: kill -9 or the kernel\'s OOM killer',
    signal.SIGSEGV: 'crashed with SIGSEGV: a fault in native code',
    signal.SIGABRT: 'aborted with SIGABRT: a failed check in native code',
    signal.SIGTERM: 'stopped by SIGTERM from outside the launcher',
    signal.SIGINT: 'stopped by SIGINT from outside the launcher',
    signal.SIGBUS: 'crashed with SIGBUS',
}


def exit_meaning(code):
    """What a node's exit code says, in a few words (Popen: -N is killed by signal N)."""
    if code < 0:
        try:
            sig = signal.Signals(-code)
        except ValueError:
            return f'killed by signal {-code}'
        return _SIGNAL_MEANING.get(sig, f'killed by {sig.name}')
    return {0: 'it ended by itself',
            1: 'it failed: its error is in the lines above',
            2: 'it refused its parameters or arguments: the line above names them'}.get(
                code, f'it failed with exit code {code}: its last lines are above')


class _Proc:
    def __init__(self, name, popen, argv):
        self.name, self.popen, self.argv, self.reported = name, popen, argv, False
        self.started = time.monotonic()
        self.respawn_at = None          # monotonic time of a pending restart
        self.spoke = threading.Event()  # set at the process's first line of output


class Launcher:
    """Runs one graph: ``Launcher(graph, args).run() -> exit code``."""

    def __init__(self, graph, args, out=None):
        self.graph, self.args = graph, args
        self.out = out or sys.stdout
        self._lock = threading.Lock()
        self._stop_reason = None
        self.procs = []
        self.restarts = {}   # node -> restarts in this run
        self.exits = {}      # node -> exit codes during the run, in order
        self._streak = {}    # node -> restarts in a row after short runs

    # -- set-up ----------------------------------------------------------------------------
    def prepare(self):
        """Resolve parameters and the environment; raises LaunchError on bad input."""
        a = self.args
        if a.duration is not None and not a.duration > 0:
            raise LaunchError(f'--duration {a.duration}: expected a number of seconds > 0')
        if a.domain_id is not None and not 0 <= a.domain_id <= 232:
            raise LaunchError(f'--domain-id {a.domain_id}: expected 0..232')
        cfg_path = a.config or os.path.join(config_dir(), f'{self.graph.name}.yaml')
        config = load_config(cfg_path)
        sets = [parse_set(s) for s in a.set]
        self.params = resolve_parameters(self.graph, config, sets)
        settings = load_launch_settings(cfg_path)
        # the graph on every host: what --plant leaves; this launch: --only / --without of it
        self.graph_nodes = self.graph.selected(a.plant)
        self.nodes = self._split(self.graph_nodes, a.only, a.without)
        self.respawn = respawn_policy(self.graph, settings, getattr(a, 'respawn', None),
                                      getattr(a, 'respawn_delay', None),
                                      started=[n.name for n in self.nodes])
        if a.plant == 'mock':                     # every plant of the graph needs its mock
            for node in (n for n in self.nodes if n.plant):
                node_module(node.name, mock=True)
        self._set_ready_subscribers()
        self.use_sim_time = (a.plant != 'none') if a.use_sim_time == 'auto' else \
            a.use_sim_time == 'true'
        from robolab_ros.dds import apply_profile  # fast-discovery Fast DDS profile (dds.py):
        env = dict(apply_profile())  # for the nodes, the recorder and this process's own clock
        if a.domain_id is not None:
            env['ROS_DOMAIN_ID'] = str(a.domain_id)
        env.setdefault('ROS_DOMAIN_ID', '0')
        env['OPENBLAS_NUM_THREADS'] = '1'
        env['PYTHONUNBUFFERED'] = '1'
        self.env = env
        self.tmp = tempfile.mkdtemp(prefix=f'robolab_{self.graph.name}_')
        self.params_path = os.path.join(self.tmp, 'params.yaml')
        with open(self.params_path, 'w') as f:
            f.write(params_file_text({n.name: self.params[n.name] for n in self.nodes},
                                     self.use_sim_time,
                                     without_clock=[n.name for n in self.nodes if not n.clock]))

    def _split(self, nodes, only, without):
        """The nodes this launch starts: ``--only`` / ``--without`` applied to ``nodes``."""
        names = [n.name for n in nodes]
        for name in (only or []) + (without or []):
            if name not in names:
                raise LaunchError(f'--only/--without {name!r}: not a node of graph '
                                  f'{self.graph.name!r} (with --plant {self.args.plant}); '
                                  f'its nodes are {", ".join(names)}')
        if only:
            return [n for n in nodes if n.name in only]
        return [n for n in nodes if n.name not in (without or [])]

    def _set_ready_subscribers(self):
        """The plant's ``ready_subscribers``: the graph's state subscribers (on every host:
        a plant started with ``--only`` waits for the nodes started elsewhere), and the
        recorder (unless the config or ``--set`` gives the list)."""
        self.ready_names = []
        if self.graph.ready is None:
            return
        selected = {n.name for n in self.graph_nodes}
        names = [n for n in self.graph.ready(self.params) if n in selected]
        if self.args.record:
            names.append(RECORDER_NODE_PREFIX + '*')
        self.ready_names = names
        for plant in (n for n in self.nodes if n.plant):
            if 'ready_subscribers' in parameter_table(plant.name):
                self.params[plant.name].setdefault('ready_subscribers', names or [''])

    # -- output ----------------------------------------------------------------------------
    def say(self, line):
        with self._lock:
            print(line, file=self.out, flush=True)

    def _pump(self, proc):
        for line in proc.popen.stdout:
            proc.spoke.set()
            self.say(f'[{proc.name}] {line.rstrip()}')
        proc.spoke.set()

    # -- processes -------------------------------------------------------------------------
    def _spawn(self, name, argv, replace=None):
        popen = subprocess.Popen(argv, env=self.env, start_new_session=True,
                                 stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                 bufsize=1)
        proc = _Proc(name, popen, argv)
        if replace is None:
            self.procs.append(proc)
        else:       # a respawn takes the place of the dead process (whose group is gone)
            self.procs[self.procs.index(replace)] = proc
        threading.Thread(target=self._pump, args=(proc,), daemon=True).start()
        self.say(f'started {name} pid={popen.pid}')
        return proc

    def start(self):
        self.recorder = None
        if self.args.record:
            # Every topic of the graph, also those appearing later; the nodes start once the
            # recorder is up (its first line), so the bag holds the run from its start.
            from robolab_ros.bag.recorder import record_command
            self.recorder = self._spawn('recorder', record_command(
                self.args.record, all_topics=True, use_sim_time=self.use_sim_time,
                polling_interval=0.1, types=self.graph.topics))
            self.recorder.spoke.wait(RECORDER_READY_TIMEOUT_S)
        for node in self.nodes:
            self._spawn(node.name, [
                sys.executable, '-m', node_module(node.name, mock=self.args.plant == 'mock'),
                '--ros-args',
                '-r', f'__node:={node.name}', '--params-file', self.params_path])

    def stop_all(self):
        """SIGINT, then SIGTERM, then SIGKILL to every process group; nodes before the
        recorder, so the bag holds the graph's last messages. Within 5 s in all."""
        nodes = [p for p in self.procs if p is not self.recorder]
        for group in (nodes, [self.recorder] if self.recorder else []):
            for sig, wait in ((signal.SIGINT, STOP_SIGINT_WAIT_S),
                              (signal.SIGTERM, STOP_SIGTERM_WAIT_S), (signal.SIGKILL, 1.0)):
                alive = [p for p in group if p.popen.poll() is None]
                if not alive:
                    break
                for p in alive:
                    try:
                        os.killpg(p.popen.pid, sig)
                    except ProcessLookupError:
                        pass
                deadline = time.monotonic() + wait
                while time.monotonic() < deadline and any(p.popen.poll() is None for p in alive):
                    time.sleep(0.02)
        for p in self.procs:  # also reap anything a node left in its group
            try:
                os.killpg(p.popen.pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass

    # -- main loop -------------------------------------------------------------------------
    def _on_signal(self, signum, _frame):
        self._stop_reason = signal.Signals(signum).name

    def run(self):
        self.prepare()
        old = {s: signal.signal(s, self._on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
        clock = _GraphMonitor(self.use_sim_time and bool(self.args.duration), self.env,
                              from_zero=self.args.plant != 'none')
        failed = False
        code = 0
        # --plant none: nobody holds a driver's clock, so the launcher watches the start the
        # same way the plant would (INTERFACES.md "Start of a graph") and --duration counts
        # from the moment the graph is ready
        waiting = self.args.plant == 'none' and bool(self.ready_names)
        t_wait = time.monotonic()
        try:
            self.start()
            while self._stop_reason is None:
                clock.spin(0.05)
                if waiting:
                    missing = clock.missing(JOINT_STATES, self.ready_names)
                    if not missing:
                        self.say(f'graph ready after {time.monotonic() - t_wait:.2f} s: '
                                 f'{JOINT_STATES} has a publisher and every node listens')
                        clock.restart()
                        waiting = False
                    elif time.monotonic() - t_wait > DRIVER_READY_TIMEOUT_S:
                        self.say(f'graph not ready after {DRIVER_READY_TIMEOUT_S:.0f} s: '
                                 f'{"; ".join(missing)}; going on anyway')
                        clock.restart()
                        waiting = False
                for p in list(self.procs):
                    rc = p.popen.poll()
                    if rc is not None and not p.reported:
                        p.reported = True
                        failed = self._on_exit(p, rc) or failed
                    elif p.respawn_at is not None and self._stop_reason is None and \
                            time.monotonic() >= p.respawn_at:
                        self._respawn(p)
                if all(p.reported and p.respawn_at is None for p in self.procs):
                    self._stop_reason = self._stop_reason or 'all exited'
                if self.args.duration and not waiting and \
                        clock.elapsed() >= self.args.duration:
                    self._stop_reason = self._stop_reason or 'duration'
            self.say(f'stopping ({self._stop_reason})')
            clock.spin(0.0)
            # the nodes' last diagnostics, one line each (INTERFACES.md "Diagnostics")
            for name in [n.name for n in self.nodes]:
                status = clock.diagnostics.get(name)
                self.say(f'diagnostics: {summary_line(status)}' if status is not None else
                         f'diagnostics: {name}: none received')
        finally:
            self.stop_all()
            clock.close()
            for s, h in old.items():
                signal.signal(s, h)
        for p in self.procs:
            if p.respawn_at is not None:
                self.say(f'{p.name}: respawn cancelled (the launcher is stopping)')
            if not p.reported:
                p.reported = True
                self.say(f'{p.name} stopped with code {p.popen.returncode}')
        if self._stop_reason == 'failure':
            code = 1
        elif failed:
            code = 3
        self.say(self.summary(code))
        return code

    # -- exits and respawns ----------------------------------------------------------------
    def _on_exit(self, p, rc):
        """Report the unexpected exit of ``p`` in one line and plan its restart; True when
        it counts as a failure (a non-zero code)."""
        now = time.monotonic()
        uptime = now - p.started
        self.exits.setdefault(p.name, []).append(rc)
        if uptime >= self.respawn.stable_s:
            self._streak[p.name] = 0
        streak = self._streak.get(p.name, 0)
        delay = None
        if p is self.recorder:
            plan = 'not respawned (the recorder never is)'
        elif not self.respawn.respawns(p.name):
            plan = 'not respawned (respawn is off for it)'
        elif self._stop_reason is not None:
            plan = 'not respawned: the launcher is stopping'
        else:
            delay = self.respawn.next_delay(p.name, streak)
            if delay is None:
                plan = (f'not respawned any more: {streak} restart{"s" * (streak != 1)} in a '
                        f'row, each run shorter '
                        f'than {self.respawn.stable_s:g} s (respawn_max '
                        f'{self.respawn.max_in_a_row})')
            else:
                plan = (f'respawning in {delay:g} s (restart {streak + 1} of at most '
                        f'{self.respawn.max_in_a_row} in a row)')
        self.say(f'{p.name} exited with code {rc} (pid {p.popen.pid}, {exit_meaning(rc)}) '
                 f'after {uptime:.1f} s; {self._consequence(p)}; {plan}')
        if delay is not None:
            p.respawn_at = now + delay
            self._streak[p.name] = streak + 1
        elif rc != 0 and self.args.exit_on_failure:
            self._stop_reason = 'failure'
        return rc != 0

    def _consequence(self, p):
        """What the exit of ``p`` means for the rest of the graph."""
        if p is self.recorder:
            return ('the nodes keep running; the bag holds what reached the disk (all but '
                    'the last 0.5 s at most): robolab bag reindex BAG makes it readable')
        if any(n.plant and n.name == p.name for n in self.nodes):
            return 'the graph has no plant now: nothing moves the robot; the others keep running'
        hold = [f'{n.name} holds or stops after its {key} ({self.params[n.name][key]:g} s)'
                for n in self.nodes if n.plant for key in ('command_timeout',
                                                           'reference_timeout')
                if key in self.params.get(n.name, {})]
        others = 'the others keep running'
        return f'{others}; if it commanded the plant, {hold[0]}' if hold else others

    def _respawn(self, old):
        """Start the node of ``old`` again (its pending restart is due)."""
        self.restarts[old.name] = self.restarts.get(old.name, 0) + 1
        self._spawn(old.name, old.argv, replace=old)

    def summary(self, code):
        """The launcher's last line: nodes, exits during the run, restarts, exit code."""
        exits = sum(len(v) for v in self.exits.values())
        restarts = sum(self.restarts.values())
        per = ', '.join(f'{n} {k}' for n, k in self.restarts.items())
        died = ', '.join(f'{n} {"/".join(str(c) for c in v)}' for n, v in self.exits.items())
        return (f'summary: {len(self.nodes)} nodes; exits during the run: {exits}'
                f'{f" ({died})" if died else ""}; restarts: {restarts}'
                f'{f" ({per})" if per else ""}; exit code {code}')


class _GraphMonitor:
    """The launcher's own node: the nodes' ``/diagnostics`` (the latest status per node) and
    the elapsed graph time for ``--duration``. Sim time: the /clock value when the simulated
    plant runs (its clock starts at 0, before the launcher may have heard it), else /clock
    seconds since the first one heard (e.g. a replayed bag). Wall time when not on sim
    time."""

    def __init__(self, use_sim_time, env, from_zero):
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rosgraph_msgs.msg import Clock

        from robolab_ros.ros.runtime import make_executor
        from robolab_ros.ros.qos import CLOCK_QOS, DIAGNOSTICS_QOS
        from robolab_ros.ros.topics import CLOCK, DIAGNOSTICS

        self.use_sim_time = use_sim_time
        self.t0_wall = time.monotonic()
        self.first = 0.0 if from_zero else None
        self.last = None
        self.diagnostics = {}
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=int(env['ROS_DOMAIN_ID']))
        self.node = rclpy.create_node('robolab_launcher', context=self.ctx)
        if use_sim_time:
            self.node.create_subscription(Clock, CLOCK, self._on_clock, CLOCK_QOS)
        self.node.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_diagnostics,
                                      DIAGNOSTICS_QOS)
        self.executor = make_executor(self.ctx)
        self.executor.add_node(self.node)

    def _on_diagnostics(self, msg):
        for status in msg.status:
            self.diagnostics[status.name] = status

    def _on_clock(self, msg):
        t = seconds(msg.clock)
        if self.first is None:
            self.first = t
        self.last = t

    def spin(self, timeout):
        """Handle what has arrived, waiting up to ``timeout`` s for the first of it."""
        deadline = time.monotonic() + timeout
        while True:
            self.executor.spin_once(timeout_sec=max(0.0, deadline - time.monotonic()))
            if time.monotonic() >= deadline:
                return

    def missing(self, topic, names):
        """What keeps ``topic`` from being ready: no publisher, or the ``names`` (a
        trailing '*' is a prefix; a node's hidden ``_NAME_latest`` helper counts for it)
        with no subscription on it."""
        out = [] if self.node.count_publishers(topic) else [f'no {topic} publisher (is the '
                                                            'driver running?)']
        from robolab_ros.ros.driver import absent_subscribers
        absent = absent_subscribers(
            (i.node_name for i in self.node.get_subscriptions_info_by_topic(topic)), names)
        if absent:
            out.append(f'no {topic} subscription from {absent}')
        return out

    def restart(self):
        """Count graph time from now (wall time; sim time counts from the next /clock)."""
        self.t0_wall = time.monotonic()
        if self.use_sim_time:
            self.first = self.last

    def elapsed(self):
        if not self.use_sim_time:
            return time.monotonic() - self.t0_wall
        return 0.0 if self.last is None else self.last - self.first

    def close(self):
        self.node.destroy_node()
        self.ctx.try_shutdown()


def launch_main(graph, argv=None, prog=None):
    """Entry of a graph script: parse ``argv``, run the graph, return the exit code."""
    parser = build_parser(prog or f'robolab launch {graph.name}')
    args = parser.parse_args(argv)
    try:
        return Launcher(graph, args).run()
    except LaunchError as exc:
        print(f'{parser.prog}: error: {exc}', file=sys.stderr)
        return 2

"""Argument parsing of ``robolab topic | node | param | doctor``: thin adapters over the verb
functions of ``topic.py``, ``node.py``, ``param.py``, ``doctor.py`` (ros2cli's layout).

Arguments are ros2's (``ros2 topic echo TOPIC [TYPE] [--once] [--field F] [--csv]`` ...).
Every error is one line ``robolab: error: ...`` on stderr with exit code 2: bad arguments,
an unknown topic or node (the line lists the known ones), bad YAML (it names the field), a
type mismatch (it names both types), a parameter the node rejects (the node's reason).
"""

import argparse
import os
import sys

from robolab_ros.errors import InputError


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise InputError(f'{self.prog}: {message}')


def _run(fn):
    """Run ``fn()`` -> exit code; InputError (and IntrospectionError) -> one line, code 2."""
    try:
        code = fn()
    except InputError as exc:
        print(f'robolab: error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 0
    except BrokenPipeError:  # ``robolab topic echo ... | head``: the reader has gone
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    return code if isinstance(code, int) else 0


def _with_graph(fn):
    from robolab_ros.ros.introspection.graph import GraphNode
    with GraphNode() as g:
        return fn(g)


def _spin_time(p):
    p.add_argument('--spin-time', type=float, default=2.0,
                   help='seconds to wait for a topic or node to be discovered (default 2)')


def _topic_parser():
    from robolab_ros.ros.introspection.topic import DEFAULT_WINDOW_SIZE
    p = _Parser(prog='robolab topic', description='ros2 topic verbs')
    sub = p.add_subparsers(dest='verb', metavar='{list,info,echo,hz,pub}')
    s = sub.add_parser('list', help='list topics')
    s.add_argument('-t', '--show-types', action='store_true')
    s.add_argument('-c', '--count-topics', action='store_true')
    s.add_argument('--include-hidden-topics', action='store_true')
    s = sub.add_parser('info', help='type, publishers, subscriptions (and QoS with -v)')
    s.add_argument('topic_name')
    s.add_argument('-v', '--verbose', action='store_true')
    s = sub.add_parser('echo', help='print messages as YAML')
    s.add_argument('topic_name')
    s.add_argument('message_type', nargs='?')
    s.add_argument('--once', action='store_true', help='print the first message and exit')
    s.add_argument('--field', help="one field, '.' between sub-fields (pose.position)")
    s.add_argument('--csv', action='store_true', help='one comma-separated line per message')
    s.add_argument('--truncate-length', '-l', type=int, default=128)
    s.add_argument('--full-length', '-f', action='store_true')
    s.add_argument('--timeout', type=float, help='stop after this many seconds')
    _spin_time(s)
    s = sub.add_parser('hz', help='average receive rate')
    s.add_argument('topic_name')
    s.add_argument('--window', '-w', type=int, default=DEFAULT_WINDOW_SIZE,
                   help=f'intervals averaged (default {DEFAULT_WINDOW_SIZE})')
    s.add_argument('--duration', type=float, help='stop after this many seconds')
    _spin_time(s)
    s = sub.add_parser('pub', help='publish a message given in YAML')
    s.add_argument('topic_name')
    s.add_argument('message_type')
    s.add_argument('values', nargs='?', default='{}')
    g = s.add_mutually_exclusive_group()
    g.add_argument('-1', '--once', action='store_true', help='publish one message and exit')
    g.add_argument('-t', '--times', type=int, default=0, help='publish N messages and exit')
    s.add_argument('-r', '--rate', type=float, default=1.0, help='Hz (default 1)')
    s.add_argument('-w', '--wait-matching-subscriptions', type=int, default=None)
    s.add_argument('-p', '--print', type=int, default=1, dest='print_nth',
                   help='print every N-th message (0: none)')
    s.add_argument('--keep-alive', type=float, default=0.1)
    return p


def topic_main(argv):
    def go():
        from robolab_ros.ros.introspection import topic
        a = _topic_parser().parse_args(argv)
        if a.verb is None:
            raise InputError('topic needs a verb: list, info, echo, hz or pub')
        if a.verb == 'list':
            return _with_graph(lambda g: topic.list_topics(
                g, a.show_types, a.count_topics, a.include_hidden_topics))
        if a.verb == 'info':
            return _with_graph(lambda g: topic.info(g, a.topic_name, a.verbose))
        if a.verb == 'echo':
            return _with_graph(lambda g: topic.echo(
                g, a.topic_name, a.message_type, a.once, a.field, a.csv,
                None if a.full_length else a.truncate_length, a.timeout, a.spin_time))
        if a.verb == 'hz':
            if a.window <= 0:
                raise InputError(f'--window {a.window}: expected a positive integer')
            return _with_graph(lambda g: topic.hz(g, a.topic_name, a.window, a.duration,
                                                  a.spin_time))
        times = 1 if a.once else a.times
        return _with_graph(lambda g: topic.pub(
            g, a.topic_name, a.message_type, a.values, a.rate, times,
            a.wait_matching_subscriptions, a.print_nth, a.keep_alive))
    return _run(go)


def _node_parser():
    p = _Parser(prog='robolab node', description='ros2 node verbs')
    sub = p.add_subparsers(dest='verb', metavar='{list,info}')
    s = sub.add_parser('list', help='list nodes')
    s.add_argument('-a', '--all', action='store_true', help='include hidden nodes')
    s.add_argument('-c', '--count-nodes', action='store_true')
    s = sub.add_parser('info', help="a node's topics, services and actions")
    s.add_argument('node_name')
    s.add_argument('--include-hidden', action='store_true')
    return p


def node_main(argv):
    def go():
        from robolab_ros.ros.introspection import node
        a = _node_parser().parse_args(argv)
        if a.verb is None:
            raise InputError('node needs a verb: list or info')
        if a.verb == 'list':
            return _with_graph(lambda g: node.list_nodes(g, a.all, a.count_nodes))
        return _with_graph(lambda g: node.info(g, a.node_name, a.include_hidden))
    return _run(go)


def _param_parser():
    p = _Parser(prog='robolab param', description='ros2 param verbs')
    sub = p.add_subparsers(dest='verb', metavar='{list,get,set,dump,load}')
    s = sub.add_parser('list', help='parameter names of one node or of all')
    s.add_argument('node_name', nargs='?')
    s.add_argument('--param-type', action='store_true')
    s = sub.add_parser('get', help='one parameter value')
    s.add_argument('node_name')
    s.add_argument('parameter_name')
    s.add_argument('--hide-type', action='store_true')
    s = sub.add_parser('set', help='set one parameter (value in YAML)')
    s.add_argument('node_name')
    s.add_argument('parameter_name')
    s.add_argument('value')
    s = sub.add_parser('dump', help="a node's parameters as a ROS 2 parameters file")
    s.add_argument('node_name')
    s.add_argument('-o', '--output', help='write to this file instead of stdout')
    s.add_argument('--all', action='store_true',
                   help="include rclpy's own parameters (use_sim_time, ...)")
    s = sub.add_parser('load', help='set the parameters of a ROS 2 parameters file')
    s.add_argument('node_name')
    s.add_argument('parameter_file')
    s.add_argument('--use-wildcard', action='store_true',
                   help="also load the '/**' section")
    return p


def param_main(argv):
    def go():
        from robolab_ros.ros.introspection import param
        a = _param_parser().parse_args(argv)
        if a.verb is None:
            raise InputError('param needs a verb: list, get, set, dump or load')
        if a.verb == 'list':
            return _with_graph(lambda g: param.list_params(g, a.node_name, a.param_type))
        if a.verb == 'get':
            return _with_graph(lambda g: param.get(g, a.node_name, a.parameter_name,
                                                   a.hide_type))
        if a.verb == 'set':
            return _with_graph(lambda g: param.set_param(g, a.node_name, a.parameter_name,
                                                         a.value))
        if a.verb == 'dump':
            return _with_graph(lambda g: param.dump(g, a.node_name, a.output, a.all))
        return _with_graph(lambda g: param.load(g, a.node_name, a.parameter_file,
                                                a.use_wildcard))
    return _run(go)


def doctor_main(argv):
    def go():
        from robolab_ros.ros.introspection import doctor
        p = _Parser(prog='robolab doctor',
                    description='check the set-up a graph needs and say what to fix')
        p.add_argument('--timeout', type=float, default=10.0,
                       help='seconds the discovery check waits for its first message')
        a = p.parse_args(argv)
        return doctor.main(a.timeout)
    return _run(go)

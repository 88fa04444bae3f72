"""Command line of the bag tools: ``robolab bag record|play|info|reindex …`` (thin over the
modules).

``main(argv) -> int`` never exits the interpreter: errors are one line on stderr and a
non-zero code (2 for a bad command line, 1 for a bad bag, topic or type).
"""

import argparse
import re
import sys
import time

from robolab_ros.bag.errors import BagError

_SIZE = re.compile(r'^\s*(\d+(?:\.\d*)?)\s*([kmgKMG]?)(?:i?[bB])?\s*$')
_UNITS = {'': 1, 'k': 1024, 'm': 1024**2, 'g': 1024**3}


class _UsageError(Exception):
    pass


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line, raised instead of exiting."""

    def error(self, message):
        raise _UsageError(f'{self.prog}: error: {message}')


def parse_size(text):
    """Bytes from ``'5000000'``, ``'5M'``, ``'64KiB'`` (binary multiples)."""
    m = _SIZE.match(str(text))
    if not m:
        raise argparse.ArgumentTypeError(f'{text!r} is not a size in bytes (e.g. 5000000, 5M)')
    return int(float(m.group(1)) * _UNITS[m.group(2).lower()])


def _nonneg_float(text):
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number') from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f'{text!r} must be >= 0')
    return value


def _positive_float(text):
    value = _nonneg_float(text)
    if value == 0:
        raise argparse.ArgumentTypeError(f'{text!r} must be > 0')
    return value


def build_parser(prog='robolab bag'):
    """The ``bag`` argument parser with ``record``, ``play``, ``info``, ``reindex``."""
    parser = _Parser(prog=prog, description='Record, replay and inspect rosbag2 bags.')
    sub = parser.add_subparsers(dest='command', required=True, parser_class=_Parser)

    rec = sub.add_parser('record', help='record topics to a bag')
    rec.add_argument('topics', nargs='*', metavar='TOPIC', help='topics to record')
    rec.add_argument('-o', '--output', metavar='BAG',
                     help='bag directory to create (default rosbag2_YYYY_MM_DD-HH_MM_SS)')
    rec.add_argument('-a', '--all', dest='all_topics', action='store_true',
                     help='record every topic, also those appearing later')
    rec.add_argument('-e', '--regex', default='', metavar='R',
                     help='record topics matching the regular expression R')
    rec.add_argument('-x', '--exclude', '--exclude-regex', dest='exclude', default='',
                     metavar='R', help='do not record topics matching R')
    rec.add_argument('-s', '--storage', default='mcap', choices=('mcap', 'sqlite3'),
                     help='storage format (default mcap)')
    rec.add_argument('-b', '--max-bag-size', type=parse_size, default=0, metavar='B',
                     help='split into a new file after about B bytes (5000000, 5M; at least '
                          '86016); 0 = never')
    rec.add_argument('-d', '--max-bag-duration', type=_nonneg_float, default=0.0,
                     metavar='S', help='split into a new file after S seconds; 0 = never')
    rec.add_argument('--use-sim-time', action='store_true',
                     help='stamp messages with /clock time instead of the system clock')
    rec.add_argument('--include-hidden-topics', dest='include_hidden', action='store_true',
                     help='let --all / --regex record hidden topics (/_...) too')
    rec.add_argument('--type', dest='types', action='append', default=[],
                     metavar='TOPIC=TYPE[@QOS,...]',
                     help='record TOPIC, subscribed at start (before it has a publisher) as '
                          'pkg/msg/Type; QOS: reliable (default) or best_effort, volatile '
                          '(default) or transient_local (repeatable)')
    rec.add_argument('-p', '--polling-interval', type=_positive_float, default=500.0,
                     metavar='MS', help='look for new topics every MS milliseconds (default '
                                        '500; rosbag2 uses 100)')

    ply = sub.add_parser('play', help='replay a bag')
    ply.add_argument('bag', metavar='BAG')
    ply.add_argument('-r', '--rate', type=_positive_float, default=1.0,
                     help='speed factor (default 1)')
    ply.add_argument('-l', '--loop', action='store_true', help='replay until stopped')
    ply.add_argument('--topics', nargs='+', default=(), metavar='TOPIC',
                     help='replay only these topics')
    ply.add_argument('-x', '--exclude', '--exclude-regex', dest='exclude', default='',
                     metavar='R', help='do not replay topics matching R')
    ply.add_argument('--start-offset', type=_nonneg_float, default=0.0, metavar='S',
                     help='start S seconds after the first message')
    ply.add_argument('--clock', nargs='?', type=_positive_float, const=40.0, default=0.0,
                     metavar='HZ', help='publish /clock from the bag time (default 40 Hz)')
    ply.add_argument('-m', '--remap', action='append', default=[], metavar='FROM:=TO',
                     help='replay topic FROM on TO (repeatable)')
    ply.add_argument('--wait-for-subscribers', type=_nonneg_float, default=2.0, metavar='S',
                     help='before the first message, wait up to S s for every topic to have '
                          'a subscriber (default 2)')

    inf = sub.add_parser('info', help='print what a bag holds')
    inf.add_argument('bag', metavar='BAG')

    rei = sub.add_parser('reindex', help='rebuild metadata.yaml (and an unfinished file\'s '
                                         'index) from the storage files, as after a crash')
    rei.add_argument('bag', metavar='BAG')
    return parser


def main(argv=None, prog='robolab bag'):
    """Run ``bag record|play|info|reindex`` with ``argv`` (default ``sys.argv[1:]``); the code."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        args = build_parser(prog).parse_args(argv)
    except _UsageError as exc:
        print(exc, file=sys.stderr)
        return 2
    except SystemExit as exc:  # --help
        return exc.code if isinstance(exc.code, int) else 0
    try:
        return _COMMANDS[args.command](args)
    except BagError as exc:
        print(f'{prog} {args.command}: error: {exc}', file=sys.stderr)
        return 1


def _record(args):
    from robolab_ros.bag.recorder import RecordOptions, record, typed_topics

    types = typed_topics(args.types)  # a bad --type is an error before anything is created
    output = args.output or time.strftime('rosbag2_%Y_%m_%d-%H_%M_%S')
    return record(RecordOptions(output=output, topics=tuple(args.topics),
                                all_topics=args.all_topics, regex=args.regex,
                                exclude=args.exclude, storage=args.storage,
                                max_bag_size=args.max_bag_size,
                                max_bag_duration=args.max_bag_duration,
                                use_sim_time=args.use_sim_time,
                                include_hidden=args.include_hidden,
                                polling_interval=args.polling_interval / 1e3,
                                types=types))


def _play(args):
    from robolab_ros.bag.player import PlayOptions, parse_remap, play

    return play(PlayOptions(bag=args.bag, rate=args.rate, loop=args.loop,
                            topics=tuple(args.topics), exclude=args.exclude,
                            start_offset=args.start_offset, clock_hz=args.clock,
                            remap=tuple(parse_remap(r) for r in args.remap),
                            wait_for_subscribers=args.wait_for_subscribers))


def _info(args):
    from robolab_ros.bag.info import bag_info, format_info

    print(format_info(bag_info(args.bag)))
    return 0


def _reindex(args):
    from robolab_ros.bag.reindex import format_reindex, reindex

    print(format_reindex(reindex(args.bag)))
    return 0


_COMMANDS = {'record': _record, 'play': _play, 'info': _info, 'reindex': _reindex}

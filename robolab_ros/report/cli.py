"""``robolab report BAG [-o DIR]``: an HTML page of plots of a recorded run.

``main(argv) -> int``: 0 with the page written (its path printed, then one line per plot the
bag's topics do not allow); 1 when BAG is not a readable bag (one line naming it); 2 for a
bad command line.
"""

import sys

from robolab_ros.argparsing import OneLineParser, parse
from robolab_ros.bag.errors import BagError


def build_parser(prog='robolab report'):
    p = OneLineParser(prog=prog, description='Write DIR/index.html with PNG plots of a bag '
                                             '(tracking, errors, forces, paths, timing).')
    p.add_argument('bag', metavar='BAG', help='rosbag2 directory')
    p.add_argument('-o', '--output', metavar='DIR', default=None,
                   help='output directory (default report_<bag name>)')
    return p


def main(argv=None, prog='robolab report'):
    argv = sys.argv[1:] if argv is None else list(argv)
    args, code = parse(build_parser(prog), argv)
    if args is None:
        return code
    from pathlib import Path

    from robolab_ros.report.html import write_report

    out = args.output or f'report_{Path(args.bag).resolve().name}'
    try:
        report = write_report(args.bag, out)
    except BagError as exc:
        print(f'{prog}: error: {exc}', file=sys.stderr)
        return 1
    except OSError as exc:
        print(f'{prog}: error: cannot write {out}: {exc.strerror}', file=sys.stderr)
        return 1
    print(f'wrote {report.index} ({len(report.pngs)} plots)')
    for line in report.missing_lines:
        print(f'  not plotted: {line}')
    return 0


if __name__ == '__main__':
    sys.exit(main())

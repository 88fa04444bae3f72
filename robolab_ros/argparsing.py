"""Command-line parsing whose errors are one line: an ArgumentParser that raises, not exits.

``parse(parser, argv)`` returns ``(args, None)``, or ``(None, code)`` after printing the one
error line (code 2) or the help (code 0), so a ``main(argv) -> int`` never exits the
interpreter.
"""

import argparse
import sys


class UsageError(Exception):
    """A bad command line; the message is the whole error line."""


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser (and its sub-parsers) whose errors raise :class:`UsageError`."""

    def error(self, message):
        raise UsageError(f'{self.prog}: error: {message}')


def parse(parser, argv):
    """``(args, None)``, or ``(None, exit code)`` with the error line on stderr or the help."""
    try:
        return parser.parse_args(argv), None
    except UsageError as exc:
        print(exc, file=sys.stderr)
        return None, 2
    except SystemExit as exc:  # --help
        return None, exc.code if isinstance(exc.code, int) else 0

"""One log line a second per kind of rejection, however fast bad input comes.

rclpy's ``throttle_duration_sec`` throttles a call site: a node that rejects goals from one
place would then hide a second, different rejection that follows the first within the
period. :class:`KindThrottle` throttles by the text of the line with its numbers taken out,
so the same mistake repeated at 1 kHz gives one line a second (the next line says how many
were not logged), while two different mistakes each get their line.
"""

import re
import time

_NUMBER = re.compile(r'[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?')


def kind_of(text):
    """``text`` with every number replaced by '#': the key lines are throttled by.

    >>> kind_of('waypoint 3 is not finite: x = 1e+300 m')
    'waypoint # is not finite: x = # m'
    """
    return _NUMBER.sub('#', text)


class KindThrottle:
    """``throttle(log_fn, text)`` calls ``log_fn(text)`` unless a line of the same kind went
    out less than ``period`` s (wall time) ago; then it only counts it.

    >>> lines, now = [], [0.0]
    >>> t = KindThrottle(1.0, clock=lambda: now[0])
    >>> for i in range(5):
    ...     t(lines.append, f'bad goal {i}')
    >>> t(lines.append, 'other mistake')
    >>> now[0] = 1.5
    >>> t(lines.append, 'bad goal 9')
    >>> lines
    ['bad goal 0', 'other mistake', 'bad goal 9 (4 more of this kind in the last 1.5 s)']
    """

    def __init__(self, period=1.0, clock=time.monotonic, max_kinds=256):
        self.period = period
        self.clock = clock
        self.max_kinds = max_kinds
        self._kinds = {}     # kind -> [wall s of the last line, lines not logged since]

    def __call__(self, log_fn, text, kind=None):
        """``kind`` (default: :func:`kind_of` the text) groups the lines throttled together:
        a caller whose errors name the field (``poses[3].pose.position.y``) passes a coarser
        one, so a flood of bad messages gives one line a second, not one per field."""
        now = self.clock()
        kind = kind_of(text) if kind is None else kind
        entry = self._kinds.get(kind)
        if entry is not None and now - entry[0] < self.period:
            entry[1] += 1
            return
        if entry is not None and entry[1]:
            text = f'{text} ({entry[1]} more of this kind in the last {now - entry[0]:.1f} s)'
        if entry is None and len(self._kinds) >= self.max_kinds:
            self._kinds.clear()       # a flood of ever new kinds: forget, stay bounded
        self._kinds[kind] = [now, 0]
        _emit(log_fn, text)


def _emit(log_fn, text):
    """``log_fn(text)``, from one call site per severity: rclpy's logger keys its calls by
    call site and raises ValueError ('Logger severity cannot be changed between calls') when
    one site logs at two severities -- as one throttle shared by info and error lines would."""
    name = getattr(log_fn, '__name__', '')
    if name == 'debug':
        return log_fn(text)
    if name == 'info':
        return log_fn(text)
    if name in ('warn', 'warning'):
        return log_fn(text)
    if name == 'error':
        return log_fn(text)
    if name == 'fatal':
        return log_fn(text)
    return log_fn(text)

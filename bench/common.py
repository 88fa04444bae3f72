"""Small helpers shared by the benchmark modules: timing and table printing.

Each ``bench/bench_*.py`` module defines ``run()`` returning a list of :class:`Table`;
``python -m bench`` (``make bench``) runs them all and prints the tables.
"""

import time
from dataclasses import dataclass, field

import numpy as np


@dataclass
class Table:
    """A titled table of rows; ``columns`` are the header cells."""

    title: str
    columns: list
    rows: list = field(default_factory=list)

    def render(self):
        cells = [[str(c) for c in self.columns]] + [[_fmt(v) for v in r] for r in self.rows]
        widths = [max(len(row[i]) for row in cells) for i in range(len(self.columns))]

        def line(row):
            return '| ' + ' | '.join(c.ljust(w) for c, w in zip(row, widths)) + ' |'

        out = [f'### {self.title}', '', line(cells[0]),
               '|' + '|'.join('-' * (w + 2) for w in widths) + '|']
        out += [line(r) for r in cells[1:]]
        return '\n'.join(out)


def _fmt(v):
    if isinstance(v, float):
        if v == 0 or 1e-2 <= abs(v) < 1e5:
            return f'{v:.3g}' if abs(v) < 100 else f'{v:.1f}'
        return f'{v:.3e}'
    return str(v)


def time_us(fn, repeat=2000, warmup=50):
    """Median and p99 wall time of ``fn()`` in microseconds over ``repeat`` calls."""
    for _ in range(warmup):
        fn()
    samples = np.empty(repeat)
    for i in range(repeat):
        t0 = time.perf_counter_ns()
        fn()
        samples[i] = (time.perf_counter_ns() - t0) / 1e3
    return float(np.median(samples)), float(np.percentile(samples, 99))

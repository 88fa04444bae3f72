"""Run every benchmark module (``bench/bench_*.py``) and print its tables.

Usage: ``python -m bench [NAME ...]`` where NAME filters modules by substring. Modules in
``NOT_BY_DEFAULT`` (long runs) run only when named: ``python -m bench soak`` (``make soak``
runs ``python -m bench.bench_soak`` with its own options).
"""

import datetime
import importlib
import pkgutil
import platform
import sys
import os

import bench

NOT_BY_DEFAULT = ('bench_soak',)   # 30 minutes: make soak


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    names = sorted(m.name for m in pkgutil.iter_modules(bench.__path__)
                   if m.name.startswith('bench_'))
    if argv:
        names = [n for n in names if any(a in n for a in argv)]
    else:
        names = [n for n in names if n not in NOT_BY_DEFAULT]
    print(f'# robolab_ros benchmarks, {datetime.date.today().isoformat()}, '
          f'Python {platform.python_version()}, {os.cpu_count()} cores')
    failed = []
    for name in names:
        mod = importlib.import_module(f'bench.{name}')
        try:
            tables = mod.run()
        except Exception as exc:  # a broken benchmark must not hide the others
            failed.append(name)
            print(f'\n{name} failed: {type(exc).__name__}: {exc}')
            continue
        for table in tables:
            print()
            print(table.render())
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())

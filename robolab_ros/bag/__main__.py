"""``python -m robolab_ros.bag record|play|info …`` (what a launcher starts as a subprocess)."""

import sys

from robolab_ros.bag.cli import main

if __name__ == '__main__':
    sys.exit(main(prog='python -m robolab_ros.bag'))

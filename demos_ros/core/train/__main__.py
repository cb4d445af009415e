"""``python -m demos_ros.core.train``: see :mod:`demos_ros.core.train.cli`."""
import sys

from demos_ros.core.train.cli import main

sys.exit(main())

"""``python -m demos_ros.core.eval``: see :mod:`demos_ros.core.eval.cli`."""
import sys

from demos_ros.core.eval.cli import main

sys.exit(main())

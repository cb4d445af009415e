"""``python -m demos_ros.core.dataset``: see :mod:`demos_ros.core.dataset.cli`."""
import sys

from demos_ros.core.dataset.cli import main

sys.exit(main())

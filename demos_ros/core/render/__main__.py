"""``python -m demos_ros.core.render``: see :mod:`demos_ros.core.render.cli`."""
import sys

from demos_ros.core.render.cli import main

sys.exit(main())

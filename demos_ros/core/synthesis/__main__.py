"""``python -m demos_ros.core.synthesis``: see :mod:`demos_ros.core.synthesis.cli`."""
import sys

from demos_ros.core.synthesis.cli import main

sys.exit(main())

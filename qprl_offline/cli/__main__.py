"""``python -m qprl_offline.cli``: the ``qprl`` command without the console script."""

import sys

from qprl_offline.cli import main

sys.exit(main())

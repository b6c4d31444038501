"""``python -m edgeagree.cli``: the ``edgeagree`` command."""

import sys

from . import main

sys.exit(main())

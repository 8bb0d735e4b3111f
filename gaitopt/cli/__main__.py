"""``python -m gaitopt.cli``: the ``gaitopt`` command."""

import sys

from .app import main

sys.exit(main())

"""``python -m gaitopt.cli``: the ``gaitopt`` command."""

import sys

from . import main

sys.exit(main())

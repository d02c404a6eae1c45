"""``python -m fwemu_drake.cli``: the ``fwemu`` command."""

import sys

from . import main

sys.exit(main())

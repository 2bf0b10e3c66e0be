"""``python -m studies.cli``: the ``pvhosting`` command."""

import sys

from . import main

sys.exit(main())

"""``python -m marc``: the same as the ``marc`` command."""

import sys

from marc.cli import main

sys.exit(main())

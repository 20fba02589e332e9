"""``python -m navlab`` works like the ``navlab`` command."""

import sys

from navlab.cli import main

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

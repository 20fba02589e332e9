"""``python -m navlab.course build|grade|check ...`` (see :mod:`navlab.course.command`)."""

import sys

from navlab.course.command import main

sys.exit(main())

"""``python -m verification``: run the verification suite."""

import sys

from .runner import main

sys.exit(main())

"""`python -m ml COMMAND` (see --help)."""

import sys

from .cli import main

sys.exit(main())

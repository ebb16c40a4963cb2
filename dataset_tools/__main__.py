"""`python -m dataset_tools COMMAND`: generate houses, inspect any file we write, feature stats."""

import sys

from .cli import main

sys.exit(main())

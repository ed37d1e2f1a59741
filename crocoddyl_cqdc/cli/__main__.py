"""``python -m crocoddyl_cqdc.cli``: the `cqdc` command."""

import sys

from .command import main

sys.exit(main())

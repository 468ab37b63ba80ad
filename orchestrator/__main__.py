"""``python -m orchestrator`` is the ``driveline`` command."""

import sys

from orchestrator.cli import main

sys.exit(main())

"""``python -m jobs.cli``: the ``wtsj`` command."""
import sys

from jobs.cli import main

sys.exit(main())

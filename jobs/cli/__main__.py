"""``python -m jobs.cli``: the ``wtsj`` command."""
from jobs.cli import run

run()

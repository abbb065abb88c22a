"""``python -m robokin`` is the ``robokin`` command."""

from robokin.cli.main import run

run()

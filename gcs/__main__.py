"""``python -m gcs``: the same as the ``gcs`` command."""
import sys

from .cli import main

sys.exit(main())

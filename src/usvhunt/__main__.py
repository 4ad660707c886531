"""``python -m usvhunt``: the command line (:func:`usvhunt.cli.main`)."""

import sys

from .cli import main

sys.exit(main())

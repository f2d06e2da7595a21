"""``python -m dfl.cli``: the command-line interface (:func:`dfl.cli.main`)."""

import sys

from .main import main

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""``python -m inflarm_opt`` works like the ``inflarm`` command."""

import sys

from .cli import main

if __name__ == "__main__":
    sys.exit(main())

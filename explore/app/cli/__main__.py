"""``python -m explore.app.cli``: the ``explore`` command."""
import sys

from explore.app.cli.entry import main

if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

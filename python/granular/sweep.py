"""``python -m granular.sweep SCENARIO... --out DIR``: a sweep from the command line (the
implementation and :func:`granular.sweep` are in ``granular._sweep``; this module is only the
entry point, so that importing the package does not import it and ``granular.sweep`` stays the
function)."""

import sys

from ._sweep import main

if __name__ == "__main__":
    sys.exit(main())

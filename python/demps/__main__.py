"""`python -m demps` is the `demps` command."""

import sys

from .cli import main

sys.exit(main())

"""`python -m granlmp` is the `granlmp` command."""

import sys

from granlmp.cli import main

sys.exit(main())

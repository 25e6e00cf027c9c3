"""`python -m padl ...` is the same CLI as `padl ...`."""

import sys

from padl.cli import main

sys.exit(main())

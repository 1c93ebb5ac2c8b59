"""``python -m lmcb.cli ...`` is ``lmcb ...``."""
import sys

from lmcb.cli import main

sys.exit(main())

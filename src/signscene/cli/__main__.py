"""``python -m signscene.cli``: the ``signscene`` command."""

import sys

from signscene.cli import main

sys.exit(main())

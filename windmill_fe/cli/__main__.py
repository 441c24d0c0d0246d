"""``python -m windmill_fe.cli``: the ``windmill`` command."""
import sys

from windmill_fe.cli.main import main

sys.exit(main())

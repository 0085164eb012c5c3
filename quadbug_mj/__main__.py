"""``python -m quadbug_mj``: the ``quadbug`` command (:mod:`quadbug_mj.cli`)."""

import sys

from quadbug_mj.cli import main

sys.exit(main())

"""``python -m quadbug_mj``: the ``quadbug`` command (:mod:`quadbug_mj.cli.app`)."""

import sys

from quadbug_mj.cli.app import main

sys.exit(main())

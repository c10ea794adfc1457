"""``python -m astrobot_mnf``: the same as the ``astrobot-mnf`` command."""

import sys

from astrobot_mnf.cli.main import main

sys.exit(main())

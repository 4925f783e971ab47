"""``python -m rrp_arm``: the same as the ``rrp-arm`` command."""

import sys

from rrp_arm.app.entry import main

sys.exit(main())

"""``python -m vehsim ...``: the command line (:mod:`vehsim.cli`), e.g. the ECU server child
that ``vehsim run --ecu udp`` starts."""

import sys

from vehsim.cli import main

sys.exit(main())

"""The control stage under the name the course's design gives it: eqs. 12-15, the controller protocol,
the baselines and the toy plant, all from :mod:`gentlegrasp_min.controllers` (their one home)."""

from gentlegrasp_min.controllers import *  # noqa: F401,F403
from gentlegrasp_min.controllers import __all__  # noqa: F401

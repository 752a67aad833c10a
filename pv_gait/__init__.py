"""pv_gait: learning to walk with partial views (learning side of the package)."""

__version__ = "0.1.0"

import pv_gait.envs  # noqa: E402,F401  (registers pv_gait/HexapodGait-v0 with Gymnasium)

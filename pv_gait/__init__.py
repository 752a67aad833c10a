"""pv_gait: learning to walk with partial views (learning side of the package)."""

__version__ = "0.1.0"

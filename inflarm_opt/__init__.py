"""inflarm-opt: optimization-based inverse statics for a two-link inflatable robot arm."""

__version__ = "0.1.0"


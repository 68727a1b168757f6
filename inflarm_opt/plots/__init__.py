"""Figures from results: one module per result kind. Every function takes results, accepts
optional axes, returns the figure and never calls ``show()``. The backend is the caller's
choice (the CLI uses Agg)."""

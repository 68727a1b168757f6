"""Figures from results: one module per result kind. Every function takes results, accepts
optional axes, returns the figure and never calls ``show()``."""

import matplotlib

matplotlib.use("Agg", force=False)

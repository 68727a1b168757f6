"""The capability map job: minimum pressure or maximum payload over a grid (issue 14)."""

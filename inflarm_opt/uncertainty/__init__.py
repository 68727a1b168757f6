"""Stiffness uncertainty: what the spread of the measured k does to an answer, and answers that
hold for all of it (worst case over the stiffness box, the linearized spread, the robust
pressure, robust compensation)."""

"""The numbers the paper reports (Section IV), in one place.

Everything that compares with the paper (the report, the regression tests, the
calibration) reads them from here.
"""

PAPER_NO_TMD = 162.66  # s, centre, Fig. 11
PAPER_OPT_MASS = 0.057  # kg
PAPER_OPT_STIFFNESS = 22.6  # N/m
PAPER_OPT_SETTLING = 5.699  # s (5.69 s in the text of Fig. 12)
PAPER_REDUCTION = 96.51  # %
PAPER_MASS_RATIO = 0.057

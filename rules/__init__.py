"""Trajectory rules of the study, as data and as small pure functions.

Holds the rule table per topology, the velocity-reduction model F_v, the
conservative safety margin SM_kons, the densimetric Froude number, the
position-coupled orientation check and backward velocity / dwell design.

May import: numpy, scipy and ``sniffpath.conventions`` only.
"""

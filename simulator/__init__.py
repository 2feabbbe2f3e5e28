"""The leak-and-sensor simulator.

Holds sensor profiles and their exact delay + first-order dynamics, concentration
fields (analytic near-field leak model, measured grids), passes of a probe along a
pose sequence, Monte Carlo detection and the calibration data.

May import: ``rules``, numpy, scipy and ``sniffpath.conventions``.
"""

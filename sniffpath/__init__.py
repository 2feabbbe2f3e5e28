"""SniffPath: plan, verify and guide tracer-gas sniffer inspection of hydrogen piping.

This package holds what every layer shares: the conventions module (units, frames,
quaternion order, tolerances), the packaged data files (seed catalogue, example
layouts) and the ``sniffpath`` command line. ``sniffpath.conventions`` imports numpy
only and may be imported from anywhere; ``sniffpath.cli`` wires all layers together
and is imported by nothing but the console script.
"""

__version__ = "0.1.0"

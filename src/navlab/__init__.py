"""navlab: localize and fly nano drones indoors from overhead cameras.

The packages follow the loop of the design: ``msp`` (protocol and drone link),
``sim`` (simulated drones, firmware and camera), and the stages built on them.
"""

__version__ = "0.1.0"

__all__ = ["__version__"]

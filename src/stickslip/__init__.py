"""stickslip: friction-induced limit cycling in a drill-string set-up.

Mihajlovic, van de Wouw, Hendriks, Nijmeijer, "Friction-induced limit cycling in flexible rotor
systems: an experimental drill-string set-up", Nonlinear Dynamics 46 (2006) 273-291.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("stickslip")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0+unknown"

"""eectl: redundant robots under end-effector commands (De Luca, Mattone, Oriolo)."""

__version__ = "0.1.0"

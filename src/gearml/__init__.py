"""gearml: find and grade tooth pitting in spur gears from vibration."""

__version__ = "0.1.0"

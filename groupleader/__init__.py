"""groupleader: group-leader detection, role categorisation and leader tracking for HRI video."""

__version__ = "0.1.0"

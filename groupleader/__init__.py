"""groupleader: group-leader detection, role categorisation and leader tracking for HRI video."""

from groupleader.core.version import __version__  # noqa: F401  (the package version, as groupleader.__version__)

"""The package version (a leaf module: :mod:`._io` reads it without importing the package)."""

__version__ = "0.1.0"

"""The version of lgraph (one place; ``pyproject.toml`` reads it).

Examples
--------
>>> from lgraph.version import __version__
>>> __version__.count(".") >= 1
True
"""

__version__ = "0.1.0"

"""sins_py: autonomous SINS alignment and rotary-rig autocalibration from Python.

The native module ``sins_py._sins_py`` is private; everything public is re-exported here.
"""

from ._sins_py import __version__

__all__ = ["__version__"]

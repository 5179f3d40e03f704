"""herald_sim: the capsize of the Herald of Free Enterprise, a model and ROS 2 nodes."""

from importlib import metadata

try:
    __version__ = metadata.version('herald_sim')
    """The package version; package.xml is its one source (setup.py reads it)."""
except metadata.PackageNotFoundError:  # imported from a source tree that is not installed
    __version__ = 'unknown'

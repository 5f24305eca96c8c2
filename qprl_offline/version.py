"""The library version, recorded in every dataset and checkpoint."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("qprl-offline")
except PackageNotFoundError:  # running from a source tree without install
    __version__ = "0.1.0"

"""qprl-offline: offline goal-conditioned RL under asymmetric traversal costs."""

from qprl_offline.version import __version__

__all__ = ["__version__"]

"""Shared analysis: MSD*(s), C_vv*(s), D*(s) and their comparison with theory.

The analysis reads only :class:`granlmp.trajectory.Trajectory`; it never branches on
the engine that produced the data.
"""

from granlmp.analysis.diffusion import DiffusionAnalysis, Results
from granlmp.analysis.synthetic import ornstein_uhlenbeck_trajectory

__all__ = ["DiffusionAnalysis", "Results", "ornstein_uhlenbeck_trajectory"]

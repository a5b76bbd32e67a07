"""Planning (paper V-D): spreading activation and the competition on the bundle map."""

from reach.shared.planning.core import *  # noqa: F401,F403
from reach.shared.planning.core import _submatrix  # noqa: F401

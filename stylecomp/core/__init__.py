"""The motion model and the style-component engine. Never imports Qt."""

from .errors import StylecompError
from .motion import Motion, unroll_quaternions
from .skeleton import Skeleton
from .threads import limit_blas

# Before the engine computes anything: its results must not depend on which thread computes
# them, or when (stylecomp.core.threads).
limit_blas()

__all__ = ["Motion", "Skeleton", "StylecompError", "unroll_quaternions"]

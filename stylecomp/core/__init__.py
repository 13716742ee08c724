"""The motion model and the style-component engine. Never imports Qt."""

from .errors import StylecompError
from .motion import Motion, unroll_quaternions
from .skeleton import Skeleton

__all__ = ["Motion", "Skeleton", "StylecompError", "unroll_quaternions"]

"""Walking motion: one sequence type, importers, and the learned motion model (paper §2)."""

from .sequence import MotionSequence

__all__ = ["MotionSequence"]

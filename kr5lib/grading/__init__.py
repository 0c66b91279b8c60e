"""Graded exercises: ``check(task_id, answer)`` after each answer, ``summary()`` at the end.

The tasks of chapter NN live in ``kr5lib.grading.chNN`` (imported when first needed); the
framework is :mod:`kr5lib.grading.core`; ``python -m kr5lib.grade`` executes notebooks and
grades them.

>>> from kr5lib import grading
>>> callable(grading.check) and callable(grading.summary)
True
"""
from .core import Mismatch, check, summary, task

__all__ = ["check", "summary", "task", "Mismatch"]

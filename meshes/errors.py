"""The error a bad case raises, in a module of its own so that every module of
:mod:`rackdyn.meshes` can raise it without importing the case schema (``case.py`` imports
``geometry.py`` to check the gear geometry; ``geometry.py`` must not import ``case.py`` back).
"""

from __future__ import annotations

__all__ = ["CaseError"]


class CaseError(ValueError):
    """A case file that cannot be used; the message names the field, value and rule."""

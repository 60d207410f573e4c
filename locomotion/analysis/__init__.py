"""Clip analysis: feet, contacts, key times, cycles, blend windows, features, roles, mirroring."""
from .annotation import Analysis, Annotation, analyse, annotate
from .mirror import mirror

__all__ = ["Annotation", "Analysis", "annotate", "analyse", "mirror"]

"""Clip analysis: feet, contacts, key times, cycles, blend windows, features, roles, mirroring."""
from .annotation import Analysis, Annotation, analyse, annotate
from .mirror import mirror
from .skate import (FootSpeed, contact_speed, foot_skate, library_ground, trace_contact_speed,
                    trace_skate)

__all__ = ["Annotation", "Analysis", "annotate", "analyse", "mirror", "FootSpeed", "foot_skate",
           "contact_speed", "library_ground", "trace_skate", "trace_contact_speed"]

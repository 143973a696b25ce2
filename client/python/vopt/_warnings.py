"""The warnings the client gives (``warnings.warn``; filter them by class)."""
from __future__ import annotations


class VoptWarning(UserWarning):
    """The base of every warning this package gives."""


class AngleUnitWarning(VoptWarning):
    """A pose given in radians (the default) with ``|theta| > 2*pi`` or
    ``|phi| > pi/2``: most likely degrees given by mistake (pass
    ``degrees=True``). Such a pose is still valid: it is taken as its
    canonical twin."""


class FlatLandscapeWarning(VoptWarning):
    """Every view scores the same MI (usually 0 bits: no view sees a visible
    sample): the returned pose is arbitrary. The field is constant, or the
    transfer function / ``fixed_range`` hides all of it."""


class SceneConfigWarning(VoptWarning):
    """``create_scene(..., exist_ok=True)`` found the scene with a
    configuration other than the keywords asked for, and kept it as it is."""

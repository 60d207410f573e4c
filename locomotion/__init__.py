"""locomotion: a real-time character locomotion controller.

Embedding API: `from locomotion import ClipLibrary, Controller, Crowd, Input`.
"""
__version__ = "0.1.0"

_LAZY = {"ClipLibrary": ("library", "ClipLibrary"),
         "Controller": ("control.controller", "Controller"),
         "Crowd": ("control.crowd", "Crowd"), "WorldPose": ("control.crowd", "WorldPose"),
         "Input": ("control.controller", "Input"),
         "Skeleton": ("model", "Skeleton"), "Clip": ("model", "Clip"), "Pose": ("model", "Pose")}


def __getattr__(name):
    # lazy so `python -m locomotion inspect` does not import the controller and renderer
    if name in _LAZY:
        import importlib
        mod, attr = _LAZY[name]
        return getattr(importlib.import_module(f".{mod}", __name__), attr)
    raise AttributeError(name)

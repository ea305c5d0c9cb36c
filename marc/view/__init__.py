"""Viewer: the meshcat replay of a run, live or from its log.

:mod:`~marc.view.scene` builds the scene from the compiled model, :mod:`~marc.view.replay`
reads what a replay shows from a run's log, :mod:`~marc.view.viewer` drives meshcat, and
:mod:`~marc.view.meshcat_server` runs meshcat's server on loopback only.
"""

from marc.view.replay import FPS, MAX_FRAMES, StudyFolderError, frame_picker, keyframes, load_run
from marc.view.scene import ROW_LENGTH, SPACING, SceneModel, colours, layout
from marc.view.viewer import LiveView, Viewer

__all__ = ["Viewer", "LiveView", "SceneModel", "StudyFolderError", "load_run", "frame_picker",
           "keyframes", "layout", "colours", "FPS", "MAX_FRAMES", "SPACING", "ROW_LENGTH"]

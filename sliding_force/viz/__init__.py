"""Figures and the Meshcat viewer of a run.

``plots`` draws the paper's figures (matplotlib).  The viewer (``viewer``,
``live``, ``offline``, ``frames``) needs the optional extra ``viewer``
(``pip install 'sliding-force[viewer]'``); meshcat is imported only when a
viewer is made.
"""

from .frames import Frames
from .live import LiveView, live_controller, watch
from .offline import OfflineWindow, notebook_html
from .replay import load_saved_run
from .screenshot import find_chromium, screenshot
from .viewer import ARM_COLOR_FALLBACK, INSTALL_HINT, Viewer, ViewerUnavailable, require_meshcat

__all__ = [
    "Frames", "LiveView", "live_controller", "watch", "OfflineWindow", "notebook_html",
    "ARM_COLOR_FALLBACK", "INSTALL_HINT", "Viewer", "ViewerUnavailable", "load_saved_run", "require_meshcat",
    "find_chromium", "screenshot",
]

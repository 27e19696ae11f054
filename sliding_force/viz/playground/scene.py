"""The playground's Meshcat scene: a window that keeps the scene tree and hands every command to the page.

:class:`SceneWindow` stands in for ``meshcat.visualizer.ViewerWindow``, as the offline window does:
a :class:`~sliding_force.viz.viewer.Viewer` drawing into it needs no Meshcat server (no second process,
no ZeroMQ socket).  Each command is packed once (msgpack, Meshcat's own encoding), kept in the scene
tree (the last object and transform of each path, its properties), and queued for the tabs that are
open; a tab that opens later gets the tree, then the commands that follow.  The page hands each one to
Meshcat's ``viewer.handle_command_bytearray``.
"""

from __future__ import annotations

import threading

import umsgpack

from ..offline import OfflineWindow

try:  # the compiled msgpack packs a frame's transforms several times faster than meshcat's pure-Python umsgpack
    from msgpack import packb as _fast_packb
except ImportError:  # pragma: no cover
    _fast_packb = umsgpack.packb

#: The commands of every frame (plain numbers and strings); objects (meshcat's typed arrays) go through umsgpack.
_HOT = ("set_transform", "set_property", "delete")


def _packb(data: dict) -> bytes:
    return _fast_packb(data) if data["type"] in _HOT else umsgpack.packb(data)

__all__ = ["SceneWindow"]


class SceneWindow(OfflineWindow):
    """A Meshcat window whose commands go to the playground's page (thread-safe)."""

    def __init__(self) -> None:
        super().__init__()
        self._lock = threading.Lock()
        self._outbox: list[bytes] = []

    def send(self, command):
        data = command.lower()
        packed = _packb(data)
        with self._lock:
            self._keep(data["type"], data["path"], packed)
            self._outbox.append(packed)

    def take(self) -> list[bytes]:
        """The packed commands sent since the last call (for the open tabs)."""
        with self._lock:
            out, self._outbox = self._outbox, []
        return out

    def tree(self) -> list[bytes]:
        """The packed commands that rebuild the scene as it stands (for a tab that opens now)."""
        with self._lock:
            out = []
            for node in self._walk():
                if node.object is not None:
                    out.append(node.object)
                out.extend(node.properties)
                if node.transform is not None:
                    out.append(node.transform)
            return out

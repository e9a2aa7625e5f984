"""A meshcat scene kept in memory and written as one HTML file, with no server.

:class:`StaticWindow` stands where meshcat's ``ViewerWindow`` does (``meshcat.Visualizer(window=...)``): it
keeps the last command of each kind per path, as meshcat's server does, and :meth:`StaticWindow.html` packs
them with meshcat's viewer script (numbers in single precision: half the size). The commands run in order as the page loads. A page opened with
``#t=1.5`` after its name stops its animation at 1.5 s (for pictures of a moment, and links to one).
"""

from __future__ import annotations

import base64
import json
from pathlib import Path

import meshcat
import umsgpack
from meshcat.servers.tree import SceneTree, find_node, walk

VIEWER_SCRIPT = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"

_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}</style></head>
<body>
<div id="meshcat-pane"></div>
<script>{viewer}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
for (const text of {commands}) {{
  viewer.handle_command_bytearray(Uint8Array.from(atob(text), c => c.charCodeAt(0)));
}}
const moment = location.hash.match(/t=([0-9.eE+-]+)/);
if (moment) {{ viewer.animator.pause(); viewer.animator.seek(parseFloat(moment[1])); }}
</script>
</body>
</html>
"""


class StaticWindow:
    """A meshcat window with no server: the scene's commands, kept per path, for :meth:`html`."""

    web_url = None

    def __init__(self):
        self.tree = SceneTree()

    def send(self, command) -> None:
        data = command.lower()
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data, force_float_precision="single")  # 1e-7 relative: sub-micron over 10 m
        kind = data["type"]
        if kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object, node.properties = packed, []
        elif kind == "set_transform":
            node.transform = packed
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed

    def commands(self) -> list[bytes]:
        """The scene as meshcat messages, in the order the viewer runs them (objects before their animation)."""
        out, animations = [], []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                animations.append(node.animation)
        return out + animations

    def html(self, title: str = "harpy_wbc") -> str:
        """A self-contained page of the scene."""
        encoded = [base64.b64encode(c).decode("ascii") for c in self.commands()]
        return _PAGE.format(title=title, viewer=VIEWER_SCRIPT.read_text(), commands=json.dumps(encoded))


    def get_scene(self) -> str:
        """The page, for meshcat's ``Visualizer.static_html()``."""
        return self.html()


def static_visualizer() -> meshcat.Visualizer:
    """A meshcat visualizer drawing into a :class:`StaticWindow` (``vis.window.html()`` gives the page)."""
    return meshcat.Visualizer(window=StaticWindow())

"""Meshcat's static HTML export, built in this process without a server.

``Visualizer.static_html()`` asks a running Meshcat server for its scene tree and wraps it in
a page with the viewer's JavaScript. Starting that server (a child Python with tornado and
ZMQ) costs about a second of every tune that writes ``replay.html``, and a second core's
worth of start-up. :class:`SceneRecorder` stands in for the server's side of the connection:
a ``meshcat.Visualizer(window=SceneRecorder())`` keeps the scene tree as the server does
(objects replace a node's properties, deletes prune it, the tree is walked in insertion
order) and :meth:`SceneRecorder.static_html` writes the same commands into the same kind of
page, each a base64 msgpack blob that the viewer replays in order.

Meshcat's own page fetches each blob as a ``data:`` URL, which a browser serves through its
network stack, in an order it does not promise. Here the page decodes the blobs itself and
hands them to the viewer in order as it loads: headless Chromium shows the Kinova's 75 MB
replay's animation in 9 s instead of 16 s (18 s instead of 38 s beside two busy processes);
small pages (the paper arm, a UR5) take about as long as before, most of it the first
drawing of the scene.
"""

from __future__ import annotations

import base64
from pathlib import Path
from typing import Any

PAGE = """<!DOCTYPE html>
<html>
    <head> <meta charset=utf-8> <title>MeshCat</title> </head>
    <body>
        <div id="meshcat-pane">
        </div>
        <script>
            {viewer}
        </script>
        <script>
            var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
            (function (commands) {{
              for (var k = 0; k < commands.length; k++) {{
                var text = atob(commands[k]), bytes = new Uint8Array(text.length);
                for (var i = 0; i < text.length; i++) bytes[i] = text.charCodeAt(i);
                commands[k] = null;
                viewer.handle_command_bytearray(bytes);
              }}
            }})([{commands}]);
        </script>
        <style>
            body {{margin: 0; }}
            #meshcat-pane {{
                width: 100vw;
                height: 100vh;
                overflow: hidden;
            }}
        </style>
        <script id="embedded-json"></script>
    </body>
</html>
"""


def _command(blob: bytes) -> str:
    """One drawing command of the page, a JavaScript string: the base64 of the msgpack blob,
    which the viewer decodes itself."""
    return '\n"' + base64.b64encode(blob).decode("ascii") + '"'


def viewer_script() -> str:
    """The viewer's JavaScript bundle, as the meshcat package ships it."""
    import meshcat

    return (Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")


class SceneRecorder:
    """The window of a ``meshcat.Visualizer`` that records the scene instead of sending it.

    Attributes:
        web_url: Empty: nothing is served.
    """

    def __init__(self) -> None:
        from meshcat.servers.tree import SceneTree

        self.tree = SceneTree()
        self.web_url = ""

    def send(self, command: Any) -> None:
        """Apply one Meshcat command to the tree, as the server does on receiving it."""
        import umsgpack
        from meshcat.servers.tree import SceneTree, find_node

        data = command.lower()
        kind = data["type"]
        path = [part for part in data["path"].split("/") if part]
        blob = umsgpack.packb(data)
        if kind == "delete":
            if not path:
                self.tree = SceneTree()
                return
            parent = find_node(self.tree, path[:-1])
            parent.pop(path[-1], None)
            return
        node = find_node(self.tree, path)
        if kind == "set_object":
            node.object, node.properties = blob, []
        elif kind == "set_transform":
            node.transform = blob
        elif kind == "set_property":
            node.properties.append(blob)
        elif kind == "set_animation":
            node.animation = blob
        else:
            raise ValueError(f"a static Meshcat scene records scene commands, not '{kind}'")

    def commands(self) -> list[bytes]:
        """The scene as the page replays it: each node's object, properties, transform and
        animation, the nodes in the order they were made."""
        from meshcat.servers.tree import walk

        out: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                out.append(node.animation)
        return out

    def static_html(self) -> str:
        """The self-contained page: the viewer's script and every command of the scene."""
        return PAGE.format(viewer=viewer_script(), commands=",".join(_command(b) for b in self.commands()))

    def get_scene(self) -> str:
        """What ``Visualizer.static_html()`` asks its window for."""
        return self.static_html()


def recording_visualizer() -> Any:
    """A ``meshcat.Visualizer`` whose scene :meth:`SceneRecorder.static_html` exports."""
    import meshcat

    return meshcat.Visualizer(window=SceneRecorder())

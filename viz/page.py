"""The viewer's HTML page: a static, self-contained export or the live viewer's page.

Both pages hold meshcat's viewer, a legend overlay (title; per Run a colour
swatch, its label and key figures; buttons for the camera presets; a hint on
the playback controls) and a status element:

* :func:`static_html` inlines meshcat's ``main.min.js`` and the scene's
  commands (msgpack, base64) and applies them in order when the page loads: the
  file opens offline, from disk, with no server running;
* :func:`live_html` loads ``main.min.js`` from the live server and receives the
  commands over its WebSocket (:mod:`mmqp.viz.live`).

The status element ``<pre id="mmqp-status">`` holds, as JSON, what the page
found in its own 3D scene (``webgl``, number of commands ``applied``, per Run
the ``ghosts``, the meshes and lines drawn and the positions of the robot's
joint nodes, the playback ``actions`` and ``time``) and any script ``errors``;
the browser test reads it from the rendered DOM.

The playback is bound (paused at t = 0) as soon as it arrives, so meshcat's
``time`` slider scrubs before the first play; a URL ending in ``#t=SECONDS``
opens the page at that time of the Runs.
"""

from __future__ import annotations

import base64
import html
import json
import os
from pathlib import Path as FilePath
from typing import Any

import meshcat
import umsgpack

from mmqp.files.atomic import atomic_write

from .scene import ROOT, Scene

__all__ = ["COMMANDS_VARIABLE", "encode_commands", "live_html", "static_html", "write_html"]

#: Name of the JavaScript array holding the embedded commands (base64 msgpack).
COMMANDS_VARIABLE = "MMQP_COMMANDS"

#: Milliseconds between two refreshes of the status element.
STATUS_PERIOD_MS = 500

_STYLE = """
body { margin: 0; font: 13px/1.35 system-ui, sans-serif; }
#meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }
#mmqp-legend { position: absolute; left: 10px; top: 10px; max-width: 460px; padding: 8px 10px;
  background: rgba(255, 255, 255, 0.88); border: 1px solid #bbb; border-radius: 4px; }
#mmqp-legend h1 { font-size: 13px; margin: 0 0 6px 0; }
#mmqp-legend .run { display: flex; align-items: flex-start; gap: 6px; margin: 3px 0; }
#mmqp-legend .swatch { flex: none; width: 14px; height: 14px; border: 1px solid #333;
  margin-top: 2px; }
#mmqp-legend .details { color: #444; }
#mmqp-legend .hint { color: #666; margin-top: 6px; font-size: 12px; }
#mmqp-legend button { font: inherit; margin-right: 4px; }
#mmqp-status { display: none; }
"""

_SCRIPT = """
(function () {
  var errors = [];
  window.addEventListener("error", function (e) { errors.push(String(e.message)); });
  var viewer = null;
  var applied = 0;
  try {
    viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
    window.viewer = viewer;
  } catch (e) { errors.push("viewer: " + e); }
  function decode(text) {
    var raw = atob(text), bytes = new Uint8Array(raw.length);
    for (var i = 0; i < raw.length; i++) { bytes[i] = raw.charCodeAt(i); }
    return bytes;
  }
  if (viewer) {
    if (%(live)s) {
      try { viewer.connect(); } catch (e) { errors.push("connect: " + e); }
    } else {
      var commands = window.%(variable)s || [];
      for (var i = 0; i < commands.length; i++) {
        try { viewer.handle_command_bytearray(decode(commands[i])); applied++; }
        catch (e) { errors.push("command " + i + ": " + e); }
      }
    }
  }
  var cameras = %(cameras)s;
  document.querySelectorAll("#mmqp-legend button[data-camera]").forEach(function (b) {
    b.addEventListener("click", function () {
      if (!viewer) { return; }
      cameras[b.dataset.camera].forEach(function (c) {
        viewer.handle_command(JSON.parse(JSON.stringify(c)));
      });
    });
  });
  function count(node, test) {
    var n = 0;
    if (node) { node.object.traverse(function (o) { if (test(o)) { n++; } }); }
    return n;
  }
  function child(node, names) {
    for (var i = 0; node && i < names.length; i++) { node = node.children[names[i]]; }
    return node || null;
  }
  // meshcat binds the clips' actions only on "play": bind them at once, paused at t = 0,
  // so the time slider scrubs before the first play; "#t=SECONDS" in the URL seeks there.
  var primed = false;
  function prime() {
    var a = viewer && viewer.animator;
    if (primed || !a || a.actions.length === 0) { return; }
    primed = true;
    if (!a.playing) { a.play(); a.pause(); }
    var m = /[#&]t=([0-9.]+)/.exec(window.location.hash);
    if (m) { a.seek(parseFloat(m[1])); a.display_progress(parseFloat(m[1])); }
  }
  function positions(node) {
    var out = {};
    if (node) {
      Object.keys(node.children).forEach(function (name) {
        var p = node.children[name].object.position;
        out[name] = [p.x, p.y, p.z];
      });
    }
    return out;
  }
  function status() {
    prime();
    var s = {webgl: false, applied: applied, runs: {}, actions: 0, errors: errors};
    if (viewer) {
      try { s.webgl = !!(viewer.renderer && viewer.renderer.getContext()); } catch (e) {}
      s.actions = viewer.animator ? viewer.animator.actions.length : 0;
      s.time = viewer.animator ? viewer.animator.time : 0;
      var root = child(viewer.scene_tree, %(root)s);
      if (root) {
        Object.keys(root.children).forEach(function (key) {
          var run = root.children[key];
          var ghosts = child(run, ["ghosts"]);
          s.runs[key] = {
            ghosts: ghosts ? Object.keys(ghosts.children).length : 0,
            ghost_meshes: count(ghosts, function (o) { return o.isMesh; }),
            robot_meshes: count(child(run, ["robot"]), function (o) { return o.isMesh; }),
            robot_nodes: positions(child(run, ["robot"])),
            lines: count(run, function (o) { return o.isLine; })
          };
        });
      }
    }
    document.getElementById("mmqp-status").textContent = JSON.stringify(s);
  }
  status();
  setInterval(status, %(period)d);
})();
"""


def encode_commands(scene: Scene) -> list[str]:
    """Return the scene's commands as base64 text of their msgpack bytes, in order."""
    return [base64.b64encode(umsgpack.packb(c)).decode("ascii") for c in scene.commands]


def _script_json(value: Any) -> str:
    """JSON safe inside a <script> element (no "</" can close it)."""
    return json.dumps(value, separators=(",", ":")).replace("</", "<\\/")


def _legend(scene: Scene) -> str:
    rows = []
    for entry in scene.legend:
        key, color = html.escape(entry.key), html.escape(entry.color)
        label, details = html.escape(entry.label), html.escape(entry.details)
        rows.append(
            f'<div class="run" data-run="{key}"><span class="swatch" style="background:{color}">'
            f'</span><span><b>{label}</b><br><span class="details">{details}</span></span></div>'
        )
    buttons = "".join(
        f'<button type="button" data-camera="{html.escape(c.name)}">'
        f"{'Top view' if c.name == 'top' else '3D view'}</button>"
        for c in scene.cameras
    )
    hint = (
        "Ghosts: translucent copies at even arc length. Black: desired path; "
        "run colour: end-effector trace; lighter: platform trace. "
        "Playback: Open Controls → Animations (play, time, timeScale)."
    )
    return (
        f'<div id="mmqp-legend"><h1>{html.escape(scene.title)}</h1>{"".join(rows)}'
        f'<div>{buttons}</div><div class="hint">{html.escape(hint)}</div></div>'
    )


def _page(scene: Scene, *, live: bool) -> str:
    cameras = {c.name: list(c.commands) for c in scene.cameras}
    script = _SCRIPT % {
        "live": "true" if live else "false",
        "variable": COMMANDS_VARIABLE,
        "cameras": _script_json(cameras),
        "root": _script_json([p for p in ROOT.split("/") if p]),
        "period": STATUS_PERIOD_MS,
    }
    if live:
        assets = '<script src="main.min.js"></script>'
        data = ""
    else:
        js_path = FilePath(meshcat.viewer_assets_path()) / "dist" / "main.min.js"
        assets = f"<script>\n{js_path.read_text(encoding='utf-8')}\n</script>"
        data = (
            f"<script>window.{COMMANDS_VARIABLE} = {_script_json(encode_commands(scene))};</script>"
        )
    return (
        '<!DOCTYPE html>\n<html>\n<head>\n<meta charset="utf-8">\n'
        f"<title>{html.escape(scene.title)}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n"
        '<div id="meshcat-pane"></div>\n'
        f"{_legend(scene)}\n"
        '<pre id="mmqp-status"></pre>\n'
        f"{assets}\n{data}\n<script>{script}</script>\n</body>\n</html>\n"
    )


def static_html(scene: Scene) -> str:
    """Return a self-contained HTML page of ``scene`` (no server, no network needed)."""
    return _page(scene, live=False)


def live_html(scene: Scene) -> str:
    """Return the live viewer's page for ``scene`` (commands come over the WebSocket)."""
    return _page(scene, live=True)


def write_html(scene: Scene, path: str | os.PathLike[str]) -> FilePath:
    """Write :func:`static_html` of ``scene`` to ``path`` atomically; return the path."""
    path = FilePath(path)
    with atomic_write(path) as f:
        f.write(static_html(scene))
    return path

"""``mmqp view``: Runs in the browser (:mod:`mmqp.viz`, imported lazily)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path as FilePath
from typing import Any

from ..errors import MmqpError
from ._shared import EXIT_OK, _DefaultsFormatter
from .commands import COMMANDS

#: The parser and command functions are private: ``mmqp.cli`` assembles them.
__all__: list[str] = []


def _add_view_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser(
        "view",
        help=COMMANDS["view"].help,
        description=(
            "Show a Run, or two in one scene, in meshcat: the robot from its URDF, the "
            "desired path (black), each Run's end-effector trace and platform trace (its "
            "colour), translucent ghosts at even arc length (at the same path points for "
            "both Runs) and the Runs' playback (Open Controls > Animations: play, time, "
            "timeScale). Without --html, serves a live viewer on 127.0.0.1 only and prints "
            "its URL (Ctrl-C or SIGTERM stops it and removes its temporary folder); it "
            "answers only requests addressed to 127.0.0.1, localhost or [::1] on its port "
            "(others get 403). With --html, writes one self-contained HTML file "
            "that opens offline in any browser. Needs `pip install mmqp[viz]`."
        ),
        formatter_class=_DefaultsFormatter,
    )
    p.add_argument("run", type=FilePath, help="a Run folder or its run.npz")
    p.add_argument("run2", type=FilePath, nargs="?", help="a second Run to compare")
    p.add_argument(
        "--strobe",
        type=int,
        default=None,
        metavar="N",
        help="ghosts per Run, 0 to 200 (default: 12)",
    )
    p.add_argument(
        "--camera", choices=("3d", "top"), default="3d", help="camera preset the scene opens with"
    )
    p.add_argument(
        "--boxes",
        action="store_true",
        help="draw meshes as their bounding boxes (a much smaller scene for TIAGo)",
    )
    out = p.add_mutually_exclusive_group()
    out.add_argument(
        "--html", type=FilePath, default=None, metavar="OUT.html", help="write a static HTML file"
    )
    out.add_argument(
        "--port",
        type=int,
        default=None,
        metavar="P",
        help="port of the live viewer on 127.0.0.1 (default: the first free from 7000)",
    )
    p.set_defaults(func=_cmd_view)


def _cmd_view(args: argparse.Namespace) -> int:
    from ..files.outputs import check_output_file

    if args.html is not None:
        check_output_file(args.html, "--html")  # before any work (exit 2)
    try:
        from .. import viz
    except ImportError as exc:
        raise MmqpError(
            f"mmqp view needs the viewer package viz and meshcat ({exc}); "
            "install them with `pip install mmqp[viz]`"
        ) from exc
    from ..results.io import load_run

    runs = [load_run(path) for path in (args.run, args.run2) if path is not None]
    labels = viz.default_labels(runs)
    options = viz.SceneOptions(
        **({} if args.strobe is None else {"strobe": args.strobe}),
        camera=args.camera,
        meshes=not args.boxes,
    )
    scene = viz.build_scene(list(zip(labels, runs, strict=True)), options)
    if args.html is not None:
        out = _write_html(viz, scene, args.html)
        size = out.stat().st_size / 1e6
        print(f"wrote {out} ({size:.1f} MB): opens offline in any browser, no server needed")
        return EXIT_OK
    from ..viz.live import sigterm_as_interrupt

    try:
        with sigterm_as_interrupt(), viz.LiveViewer(scene, port=args.port) as viewer:
            print(f"live viewer: {viewer.url}  (listening on 127.0.0.1 only; Ctrl-C stops it)")
            sys.stdout.flush()
            viewer.wait()
    except KeyboardInterrupt:  # Ctrl-C or SIGTERM: the viewer has closed, its folder is gone
        print("stopping the live viewer", file=sys.stderr)
    return EXIT_OK


def _write_html(viz: Any, scene: Any, path: FilePath) -> FilePath:
    """Write the page at ``path``; if that fails, under the temporary folder, and say so."""
    from ..files.outputs import fallback_folder

    try:
        return viz.write_html(scene, path)
    except OSError as exc:
        fallback = fallback_folder("view") / path.name
        out = viz.write_html(scene, fallback)
        print(
            f"mmqp view: error: could not write {path} ({exc}); wrote {out} instead",
            file=sys.stderr,
        )
        return out

"""The teaching commands of the ``pneumo`` command line: ``animate`` and ``serve``.

:func:`add_teaching_commands` adds their parsers; each parser's ``handler``
runs it.  Importing this module is cheap: matplotlib, FastAPI and uvicorn are
imported when a command runs.
"""

from __future__ import annotations

import argparse
import errno
import math
import os
import socket
import sys
from pathlib import Path
from typing import Any

from pneumo.errors import InputError

DEFAULT_PORT = 8765


def _number(kind: str, low: float, high: float, inclusive: bool = False) -> Any:
    """A parser of a number above ``low`` (at least ``low`` when ``inclusive``), at most
    ``high``."""
    allowed = f"a number from {low:g} to {high:g}" if inclusive else \
        f"a number > {low:g} and at most {high:g}"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid {kind} {text!r}: {allowed}") from None
        above = value >= low if inclusive else value > low
        if not (math.isfinite(value) and above and value <= high):
            raise argparse.ArgumentTypeError(f"invalid {kind} {text!r}: {allowed}")
        return value

    return parse


def _whole(kind: str, low: int, high: int) -> Any:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"invalid {kind} {text!r}: a whole number from "
                                             f"{low} to {high}") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"invalid {kind} {text!r}: a whole number from "
                                             f"{low} to {high}")
        return value

    return parse


def _pressure_range(text: str) -> tuple[float, float]:
    """``LO:HI`` in bar abs as a pair of absolute pressures [Pa]."""
    lo_text, sep, hi_text = text.partition(":")
    try:
        lo, hi = float(lo_text), float(hi_text)
    except ValueError:
        lo = hi = math.nan
    if not sep or not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo < hi <= 1000):
        raise argparse.ArgumentTypeError(f"invalid pressure range {text!r}: LO:HI in bar abs "
                                         "with 0 <= LO < HI, e.g. 1:8")
    return lo * 1e5, hi * 1e5


def add_teaching_commands(sub: Any) -> None:
    """Add ``animate`` and ``serve`` to the subparsers ``sub``."""
    anim = sub.add_parser(
        "animate", help="write an animated cut-away of the cylinder with its scopes",
        description="Run a scenario and write an animation: the circuit diagram in ISO 1219 "
        "symbols with every valve shifting to its position, every piston moving, the lines "
        "coloured by their pressure and arrows where air flows; the cylinder cut away with "
        "piston, rod and load moving to scale, each chamber coloured by its pressure (colour "
        "bar in bar abs); and the chamber pressures and the position over time with a "
        "cursor that follows the animation. GIF needs nothing extra; MP4 needs ffmpeg "
        "(Debian package 'ffmpeg').",
        epilog="Example: pneumo animate paper -o paper.gif --speed 0.25. Exit codes: 0 "
        "success; 2 bad input; 3 the solver could not finish.")
    anim.add_argument("scenario", metavar="FILE",
                      help="scenario file, or the name of a built-in scenario (e.g. paper)")
    anim.add_argument("-o", "--output", metavar="OUT", required=True,
                      help="the animation to write: a .gif or .mp4 file")
    anim.add_argument("--speed", type=_number("speed", 0.0, 100.0), default=None,
                      help="simulated seconds per second of animation (0.1 is ten times "
                      "slower than real time; default: slow motion in which the shortest "
                      "stroke lasts 2 s of video, at most real time)")
    anim.add_argument("--fps", type=_number("frame rate", 1.0, 120.0, inclusive=True),
                      default=20.0, help="frames per second of the animation, 1 to 120 "
                      "(default 20)")
    anim.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append",
                      default=[], help="override a parameter, as for 'pneumo run'")
    anim.add_argument("--pressure-range", metavar="LO:HI", type=_pressure_range, default=None,
                      help="the colour scale of the chambers and lines in bar abs, e.g. 1:8 "
                      "(default: the ambient pressure to the scenario's highest supply "
                      "pressure, the same for every run of the scenario)")
    anim.add_argument("-q", "--quiet", action="store_true", help="print nothing on success")
    anim.set_defaults(handler=_animate)

    serve = sub.add_parser(
        "serve", help="start the local teaching page in the browser",
        description="Start a local web page to choose a scenario, edit its parameters, run "
        "it and watch the piston, the load, the valve and the scopes. Works with no "
        "internet: every script and style ships inside the package.",
        epilog="Scenarios offered: the built-in ones and every scenario file under the "
        "--examples folders (default: $PNEUMO_EXAMPLES, else ./examples if it exists). "
        "Stop with Ctrl-C. Exit code 2 when the port is in use or an option is wrong.")
    serve.add_argument("--host", default="127.0.0.1",
                       help="address to listen on (default 127.0.0.1: this computer only)")
    serve.add_argument("--port", type=_whole("port", 0, 65535), default=DEFAULT_PORT,
                       help=f"port to listen on (default {DEFAULT_PORT}; 0 picks a free one)")
    serve.add_argument("--examples", metavar="DIR", action="append", default=None,
                       help="a folder of scenario files to offer besides the built-in ones "
                       "(repeatable)")
    serve.add_argument("--workers", type=_whole("worker count", 1, 64), default=None,
                       help="worker processes running simulations (default: 2, or fewer "
                       "cores)")
    serve.add_argument("--queue", type=_whole("queue length", 1, 10_000), default=64,
                       help="most runs running or waiting at once (default 64); more are "
                       "refused with 'busy'")
    serve.add_argument("--max-time", type=_number("simulated time", 0.0, 3600.0),
                       default=20.0, help="longest simulated time a run may ask for [s] "
                       "(default 20)")
    serve.add_argument("--max-points", type=_whole("sample count", 10, 10_000_000),
                       default=100_000, help="most time samples a run may record (default "
                       "100000)")
    serve.add_argument("--max-seconds", type=_number("run time", 0.0, 3600.0), default=30.0,
                       help="wall-clock budget of one run [s] (default 30); a run over it is "
                       "stopped and its worker replaced")
    serve.add_argument("--max-steps", type=_whole("step count", 10, 10_000_000),
                       default=200_000, help="most solver steps of one run (default 200000)")
    serve.add_argument("--max-memory", type=_whole("memory", 256, 1_048_576), default=2048,
                       help="address space of each worker process [MiB] (default 2048); a run "
                       "needing more is refused")
    serve.add_argument("--client-timeout", type=_number("time", 0.0, 600.0), default=10.0,
                       help="seconds a client has to send a request's head, and again its "
                       "body, and to take some of an answer (default 10); slower "
                       "connections are closed")
    serve.set_defaults(handler=_serve)


def _animate(args: argparse.Namespace) -> int:
    from pneumo.teaching.writers import animate

    out = animate(args.scenario, args.output, args.overrides, speed=args.speed, fps=args.fps,
                  p_range=args.pressure_range)
    if not args.quiet:
        how = ("" if args.speed is not None else
               ", slow motion: the shortest stroke lasts 2 s" if out["speed"] < 1.0 else "")
        print(f"wrote {args.output}: {out['frames']} frames at {args.fps:g} fps, "
              f"{out['speed']:.3g}x speed{how} (rendered in {out['render_s']:.1f} s)")
    return 0


def _examples(given: list[str] | None) -> list[Path]:
    if given is not None:
        return [Path(p) for p in given]
    env = os.environ.get("PNEUMO_EXAMPLES")
    if env:
        return [Path(p) for p in env.split(os.pathsep) if p]
    return [Path("examples")] if Path("examples").is_dir() else []


def bind(host: str, port: int) -> socket.socket:
    """A listening socket on ``host:port``; a port in use is an :class:`InputError`."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror:
        raise InputError("--host", host, "an address of this computer, e.g. 127.0.0.1") from None
    family, kind, proto, _, address = infos[0]
    sock = socket.socket(family, kind, proto)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind(address)
    except OSError as exc:
        sock.close()
        if exc.errno == errno.EADDRINUSE:
            raise InputError("--port", port, "already in use by another program; choose "
                             "another with --port (0 picks a free one)") from None
        raise InputError("--host", host, f"cannot listen there: {exc.strerror}") from None
    sock.listen(128)
    sock.set_inheritable(True)
    return sock


def _serve(args: argparse.Namespace) -> int:
    sock = bind(args.host, args.port)
    import uvicorn

    from pneumo.io.addresses import exposure_warning
    from pneumo.teaching.catalogue import catalogue
    from pneumo.teaching.jobs import Limits
    from pneumo.teaching.limits import TimedH11Protocol
    from pneumo.teaching.server import create_app

    workers = args.workers or max(1, min(2, os.cpu_count() or 1))
    limits = Limits(max_time=args.max_time, max_points=args.max_points, workers=workers,
                    queue=args.queue, max_seconds=args.max_seconds, max_steps=args.max_steps,
                    body_seconds=args.client_timeout, max_memory=args.max_memory * 2**20)
    hosts = [args.host, socket.gethostname(), socket.getfqdn()]
    app = create_app(catalogue(_examples(args.examples)), limits, hosts=hosts)
    host, port = sock.getsockname()[:2]
    shown = f"[{host}]" if ":" in host else host
    warning = exposure_warning(host, "run simulations", "--host 127.0.0.1")
    if warning is not None:
        print(warning, file=sys.stderr, flush=True)
    print(f"pneumo: serving on http://{shown}:{port}/ ({workers} workers; Ctrl-C to stop)",
          flush=True)
    # idle keep-alive connections close after 5 s, a request head must arrive within
    # --client-timeout (TimedH11Protocol), and a stop waits at most 3 s for answers in flight
    protocol = type("Protocol", (TimedH11Protocol,), {"head_timeout": args.client_timeout})
    config = uvicorn.Config(app, log_level="warning", lifespan="on", http=protocol,
                            timeout_keep_alive=5, timeout_graceful_shutdown=3)
    server = uvicorn.Server(config)
    try:
        server.run(sockets=[sock])
    finally:
        sock.close()
    print("pneumo: stopped", file=sys.stderr)
    return 0

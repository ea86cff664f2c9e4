"""``pneumo serve-plant``: the scenario's plant served to a PLC over Modbus TCP / OPC UA."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import errno
import logging
import signal
import socket
import sys
import time
from typing import Any

from pneumo.errors import InputError

DEFAULT_HOST = "127.0.0.1"
#: the register maps served: every output on a 16-bit card, or the [control] sensors
SENSORS = ("card", "control")


def add_commands(sub: Any) -> None:
    """The ``serve-plant`` subcommand."""
    srv = sub.add_parser(
        "serve-plant", help="serve the plant to a PLC over Modbus TCP or OPC UA",
        description="Run the scenario's plant in real time at a fixed step and serve it: "
        "coils for the solenoids, discrete inputs for the reed switches, input registers "
        "for the sensors (16-bit counts), holding registers for the openings and the load "
        "force (see --map and docs/virtual-commissioning.md); with --sensors control what "
        "the scenario's [control] controller reads instead, scan by scan.  Binds to "
        "127.0.0.1 unless "
        "a host is given.  A write outside an input's range is refused (Modbus ILLEGAL DATA "
        "VALUE, OPC UA BadOutOfRange); a step the solver cannot take sends the plant back "
        "to its last good state, counted in plant.faults, and serving goes on.  Stops "
        "within a second of Ctrl-C or SIGTERM (or after --duration) and reports the "
        "overruns and the step jitter.",
        epilog="Exit codes: 0 stopped; 2 bad input (port in use, bad address, bad option); "
        "3 the solver could not take the first step.")
    srv.add_argument("scenario", metavar="FILE", help="scenario file or built-in name")
    srv.add_argument("--modbus", metavar="[HOST:]PORT",
                     help="serve Modbus TCP here (e.g. 5020 or 0.0.0.0:502)")
    srv.add_argument("--opcua", metavar="[HOST:]PORT",
                     help="serve OPC UA here (e.g. 4840): one variable per input and output")
    srv.add_argument("--cert", metavar="PATH",
                     help="the OPC UA server's certificate (DER or PEM) beyond loopback "
                     "(default: a self-signed one made at start)")
    srv.add_argument("--key", metavar="PATH", help="the private key (PEM) of --cert")
    srv.add_argument("--map", nargs="?", const="table", choices=("table", "csv"),
                     help="print the register map (as a table, or as CSV) and exit")
    srv.add_argument("--step", default=None,
                     help="the fixed plant step (default '1 ms', with --sensors control the "
                     "scenario's scan; 0.1 to 100 ms)")
    srv.add_argument("--sensors", choices=SENSORS, default="card",
                     help="card: every output as a 16-bit analog card's counts (default); "
                     "control: what the scenario's [control] table's controller reads (its "
                     "sensors' counts, noise and delays) and its valves' actuation, one scan "
                     "per step; in lockstep one scan per read of the input registers")
    srv.add_argument("--speed", type=float, default=1.0,
                     help="plant seconds per wall-clock second, 0.1 to 10 (default 1)")
    srv.add_argument("--lockstep", action="store_true",
                     help="advance the plant one step per request answered instead of with "
                     "the wall clock (deterministic tests)")
    srv.add_argument("--duration", type=float, metavar="SECONDS",
                     help="stop after this many wall-clock seconds (default: run until "
                     "Ctrl-C)")
    srv.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append",
                     default=[], help="override a parameter, as for 'pneumo run'")
    srv.set_defaults(handler=_serve)
    plc = sub.add_parser(
        "soft-plc", help="build the scenario's controller into a libmodbus soft PLC",
        description="Write the scenario's controller as C (as export-controller --target c "
        "does) with a main that scans it against 'pneumo serve-plant' over Modbus TCP "
        "(libmodbus), and compile it to DIR/softplc.  Run it as 'DIR/softplc HOST PORT "
        "SCANS REALTIME': REALTIME 1 sleeps to each scan, 0 scans as fast as the server "
        "answers (with serve-plant --lockstep --step of half a scan).  Needs gcc and the "
        "Debian package libmodbus-dev.")
    plc.add_argument("scenario", metavar="FILE", help="a scenario with a [control] table")
    plc.add_argument("-o", "--output", metavar="DIR", required=True,
                     help="folder to write into (created if missing)")
    plc.add_argument("--sensors", choices=SENSORS, default="card",
                     help="the register map of 'serve-plant --sensors' it will scan against "
                     "(default card)")
    plc.add_argument("--set", dest="overrides", metavar="KEY=VALUE", action="append",
                     default=[], help="override a parameter, as for 'pneumo run'")
    plc.set_defaults(handler=_soft_plc)


def _soft_plc(args: argparse.Namespace) -> int:
    from pneumo.commissioning.softplc import build_softplc
    from pneumo.export.commands import controller_of
    from pneumo.io.paths import check_output_folder
    from pneumo.simulation import load

    out = check_output_folder("-o", args.output)
    sim = load(args.scenario, args.overrides)
    ctl = controller_of(sim)
    regmap = served_map(sim, args.sensors)[1]
    out.mkdir(exist_ok=True)
    exe = build_softplc(ctl, sim, regmap, out)
    print(f"wrote {exe}: run 'pneumo serve-plant {args.scenario} --sensors {args.sensors} "
          "--modbus 5020' and then "
          f"'{exe} 127.0.0.1 5020 {round(sim.scenario.simulation.t_end / ctl.scan)} 1'")
    return 0


def served_map(sim: Any, sensors: str) -> tuple[Any, Any]:
    """The plant to serve and its register map, for ``--sensors`` ``card`` or ``control``."""
    from pneumo.commissioning.regmap import build
    from pneumo.commissioning.sensed import SensedPlant, build_sensed_map

    if sensors == "control":
        if sim.control is None:
            raise InputError("--sensors", sensors, "card for a scenario without a [control] "
                             "table (control serves what its controller reads)")
        sensed = SensedPlant(sim)
        return sensed, build_sensed_map(sensed, sim.name)
    plant = sim.plant(follow_schedule=False)
    return plant, build(plant, sim.name)


def parse_endpoint(option: str, text: str) -> tuple[str, int]:
    """``[HOST:]PORT`` as (host, port); the host defaults to 127.0.0.1.

    >>> parse_endpoint("--modbus", "5020")
    ('127.0.0.1', 5020)
    >>> parse_endpoint("--modbus", "0.0.0.0:502")
    ('0.0.0.0', 502)
    """
    host, sep, port_text = text.rpartition(":")
    if not sep:
        host = DEFAULT_HOST
    host = host.strip("[]") or DEFAULT_HOST
    try:
        port = int(port_text)
    except ValueError:
        port = -1
    if not 0 <= port <= 65535:
        raise InputError(option, text, "[HOST:]PORT with a port from 0 to 65535, such as "
                         "5020 or 127.0.0.1:5020")
    return host, port


def check_bind(option: str, host: str, port: int) -> None:
    """Refuse, in one line, an address that cannot be bound (unknown host, port in use)."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except (socket.gaierror, UnicodeError):
        raise InputError(option, f"{host}:{port}", "a host name or address of this "
                         "computer (such as 127.0.0.1)") from None
    family, kind, proto, _, addr = infos[0]
    with socket.socket(family, kind, proto) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind(addr)
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise InputError(option, f"{host}:{port}", "a free port: this one is in use "
                                 "(another server, or an earlier serve-plant still "
                                 "running)") from None
            raise InputError(option, f"{host}:{port}", "an address of this computer "
                             f"({exc.strerror})") from None


def require(module: str, extra: str) -> None:
    """Refuse in one line when an optional dependency is not installed."""
    import importlib.util

    if importlib.util.find_spec(module) is None:
        raise InputError("", None, f"this needs the package {module}: pip install "
                         f"'pneumo[{extra}]'")


def _serve(args: argparse.Namespace) -> int:
    from pneumo.simulation import load
    from pneumo.units import UnitError, parse_quantity

    try:
        step = parse_quantity(args.step or "1 ms", "time")
    except UnitError as exc:
        raise InputError("--step", args.step, str(exc)) from None
    if not 1e-4 <= step <= 0.1:
        raise InputError("--step", args.step, "a step from 0.1 ms to 100 ms, such as '1 ms'")
    if args.sensors == "control" and args.opcua:
        raise InputError("--sensors", args.sensors, "card with --opcua (the control sensors' "
                         "counts are served over Modbus only)")
    if not 0.1 <= args.speed <= 10.0:
        raise InputError("--speed", args.speed, "a speed factor from 0.1 to 10")
    if args.duration is not None and not args.duration > 0:
        raise InputError("--duration", args.duration, "a number of seconds > 0")
    endpoints: dict[str, tuple[str, int]] = {}
    if args.map is None:
        if not args.modbus and not args.opcua:
            raise InputError("serve-plant", None, "give --modbus [HOST:]PORT, --opcua "
                             "[HOST:]PORT (or both), or --map to print the register map")
        for option, text in (("--modbus", args.modbus), ("--opcua", args.opcua)):
            if text:
                endpoints[option] = parse_endpoint(option, text)
        if args.opcua and args.lockstep and not args.modbus:
            raise InputError("--lockstep", None, "lockstep counts Modbus requests: give "
                             "--modbus too")
        for option, (host, port) in endpoints.items():
            check_bind(option, host, port)
        if "--modbus" in endpoints:  # OPC UA beyond loopback needs a login: no warning
            from pneumo.io.addresses import exposure_warning

            host, port = endpoints["--modbus"]
            warning = exposure_warning(host, "read the plant and write its inputs (Modbus "
                                       "TCP has no login)", f"--modbus 127.0.0.1:{port}")
            if warning is not None:
                print(warning, file=sys.stderr, flush=True)
    sim = load(args.scenario, args.overrides)
    plant, regmap = served_map(sim, args.sensors)
    if args.sensors == "control":
        scan = plant.scan
        if args.step is not None and abs(step - scan) > 1e-9 * scan:
            raise InputError("--step", args.step, f"the scenario's scan ({scan * 1e3:g} ms) "
                             "with --sensors control, or no --step")
        step = scan
    if args.map is not None:
        print(regmap.table() if args.map == "table" else regmap.csv(), end="\n"
              if args.map == "table" else "")
        return 0
    for option, module in (("--modbus", "pymodbus"), ("--opcua", "asyncua")):
        if option in endpoints:
            require(module, "commissioning")
    certificate = None
    if "--opcua" in endpoints:
        from pneumo.commissioning.opcua import check_credentials
        from pneumo.commissioning.ua_security import given_certificate

        check_credentials(*endpoints["--opcua"])
        certificate = given_certificate(args.cert, args.key)
    elif args.cert or args.key:
        raise InputError("--cert" if args.cert else "--key", args.cert or args.key,
                         "nothing without --opcua (the certificate is the OPC UA server's)")
    args.certificate = certificate
    return asyncio.run(_run(sim.name, plant, regmap, step, args, endpoints))


async def _run(name: str, plant: Any, regmap: Any, step: float, args: argparse.Namespace,
               endpoints: dict[str, tuple[str, int]]) -> int:
    from pneumo.commissioning.runtime import PlantRuntime

    logging.basicConfig(stream=sys.stderr, format="pneumo: %(message)s", level=logging.WARNING)
    for noisy in ("pymodbus", "asyncua"):
        logging.getLogger(noisy).setLevel(logging.CRITICAL)
    # the pacing thread waits for the interpreter lock at most this long [s]
    sys.setswitchinterval(2e-4)
    runtime = PlantRuntime(plant, regmap, step=step, speed=args.speed, lockstep=args.lockstep)
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    servers: list[Any] = []
    closers: list[Any] = []
    lines = []
    if "--modbus" in endpoints:
        from pneumo.commissioning.modbus import make_server

        host, port = endpoints["--modbus"]
        server = make_server(runtime, host, port)
        if not await server.listen():
            raise InputError("--modbus", args.modbus, "an address this computer can listen on")
        servers.append(server)
        closers.append(server.shutdown)
        bound = port or _bound_port(server)
        lines.append(f"modbus tcp://{host}:{bound}")
    if "--opcua" in endpoints:
        from pneumo.commissioning.opcua import start_server

        host, port = endpoints["--opcua"]
        ua, url = await start_server(runtime, host, port, args.certificate)
        closers.append(ua.stop)
        lines.append(url)
    per = "read of the input registers" if runtime.scanned else "request"
    mode = f"lockstep, one step per {per}" if args.lockstep else f"{args.speed:g}x real time"
    if runtime.scanned:
        mode += "; the [control] sensors and actuation"
    print(f"serving the plant of {name} on {', '.join(lines)}; step {step * 1e3:g} ms, {mode}; "
          f"{len(regmap.registers)} registers (--map lists them); Ctrl-C stops", flush=True)
    runtime.start()
    started = time.perf_counter()
    try:
        while not stop.is_set() and not runtime.stopped:
            timeout = 0.1
            if args.duration is not None:
                left = args.duration - (time.perf_counter() - started)
                if left <= 0:
                    break
                timeout = min(timeout, left)
            with contextlib.suppress(TimeoutError):
                await asyncio.wait_for(stop.wait(), timeout)
    finally:
        runtime.stop()
        for close in closers:
            # a server failing to close must not hide the report
            with contextlib.suppress(Exception):
                await close()
    print(runtime.report(), flush=True)
    return 0


def _bound_port(server: Any) -> int:
    """The port a server listening on port 0 got."""
    transport = getattr(server, "transport", None)
    sockets = getattr(transport, "sockets", None) or []
    return int(sockets[0].getsockname()[1]) if sockets else 0

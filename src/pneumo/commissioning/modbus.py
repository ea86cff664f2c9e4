"""The plant's registers as a Modbus TCP server (pymodbus).

Every request is answered from :class:`~pneumo.commissioning.runtime.PlantRuntime`:
a read outside the map gets the exception ILLEGAL DATA ADDRESS, a write outside
it the same, a value outside a register's range ILLEGAL DATA VALUE; each refusal
is counted and logged and the server goes on.  A client that leaves before its
answers costs one debug line, not a warning per answer
(:class:`LeavingClientHandler`).  In lockstep mode the plant
advances one step after each answered request (a plant stepped scan by scan: one scan
at each read of the input registers, :class:`~pneumo.commissioning.runtime.PlantRuntime`).
"""

from __future__ import annotations

import logging
from typing import Any

from pymodbus.constants import ExcCodes
from pymodbus.datastore import ModbusServerContext
from pymodbus.pdu import ModbusPDU
from pymodbus.server import ModbusTcpServer
from pymodbus.server.requesthandler import ServerRequestHandler

from pneumo.commissioning.regmap import COIL, DISCRETE, HOLDING, INPUT
from pneumo.commissioning.runtime import PlantRuntime

log = logging.getLogger("pneumo.commissioning")

#: the table each function code addresses
FUNCTION_TABLES = {1: COIL, 5: COIL, 15: COIL, 2: DISCRETE, 4: INPUT,
                   3: HOLDING, 6: HOLDING, 16: HOLDING, 22: HOLDING, 23: HOLDING}


class PlantContext(ModbusServerContext):
    """pymodbus's datastore interface, answered from the runtime (every device id)."""

    def __init__(self, runtime: PlantRuntime):  # no super().__init__: no datastore of its own
        self.runtime = runtime
        self.old_simulator = True  # pymodbus then calls the two methods below as they are
        self.simdevices = []

    def device_ids(self) -> list[int]:
        """Every device id is the plant."""
        return [0]

    async def async_getValues(  # noqa: N802 - pymodbus's name
            self, device_id: int, func_code: int, address: int, count: int = 1
    ) -> list[int] | list[bool] | ExcCodes:
        """Read ``count`` values of the table ``func_code`` addresses."""
        table = FUNCTION_TABLES.get(func_code)
        if table is None:
            self.runtime.refuse(f"function code {func_code}: not served")
            return ExcCodes.ILLEGAL_FUNCTION
        values = self.runtime.read(table, address, count)
        if values is None:
            return ExcCodes.ILLEGAL_ADDRESS
        if table in (COIL, DISCRETE):
            return [bool(v) for v in values]
        return values

    async def async_setValues(  # noqa: N802 - pymodbus's name
            self, device_id: int, func_code: int, address: int, values: Any
    ) -> ExcCodes | None:
        """Write values to the table ``func_code`` addresses."""
        table = FUNCTION_TABLES.get(func_code)
        if table is None:
            self.runtime.refuse(f"function code {func_code}: not served")
            return ExcCodes.ILLEGAL_FUNCTION
        refusal = self.runtime.write(table, address, [int(v) for v in values])
        if refusal is None:
            return None
        return ExcCodes.ILLEGAL_ADDRESS if refusal.kind == "address" else ExcCodes.ILLEGAL_VALUE


class LeavingClientHandler(ServerRequestHandler):
    """pymodbus's connection handler, answering nothing once its client has gone.

    A client that sends a burst of requests and leaves would otherwise have every
    answer written to a closed connection, and asyncio warns ``socket.send() raised
    exception.`` for each one after the fifth.  The answers are dropped instead
    (not counted as served requests) and the leaving is logged once, at debug level.
    """

    def server_send(self, pdu: Any, addr: Any) -> None:
        """Send ``pdu``, unless the connection is closed or closing."""
        transport: Any = self.transport
        if transport is None or transport.is_closing():
            if not getattr(self, "_gone_logged", False):
                self._gone_logged = True
                peer = transport.get_extra_info("peername") if transport is not None else None
                log.debug("a Modbus client%s left before its answers; they are dropped",
                          f" ({peer[0]}:{peer[1]})" if peer else "")
            return
        super().server_send(pdu, addr)


class PlantServer(ModbusTcpServer):
    """pymodbus's TCP server with :class:`LeavingClientHandler` for each connection."""

    def callback_new_connection(self) -> LeavingClientHandler:
        """The handler of a new connection."""
        return LeavingClientHandler(self, self.trace_packet, self.trace_pdu,
                                    self.trace_connect)


def make_server(runtime: PlantRuntime, host: str, port: int) -> ModbusTcpServer:
    """A pymodbus TCP server on ``host:port`` answering from ``runtime`` (not started)."""

    def trace_pdu(sending: bool, pdu: ModbusPDU) -> ModbusPDU:
        if sending:
            runtime.requests += 1
            if runtime.lockstep and not runtime.scanned and not runtime.stopped:
                runtime.step_once()
        return pdu

    def trace_connect(connected: bool) -> None:
        if connected:
            runtime.connections += 1

    return PlantServer(PlantContext(runtime), address=(host, port), trace_pdu=trace_pdu,
                       trace_connect=trace_connect)

"""The plant as an OPC UA server (asyncua).

Under ``Objects/Plant`` the folder ``Inputs`` has one writable variable per plant
input (solenoids Boolean, openings and load forces Double) and ``Outputs`` one
read-only variable per output and reed switch, with the plant time ``plant.t``.
Browse names and string node ids are the signal names (``ns=N;s=cylinder.x``);
each variable carries the standard ``EngineeringUnits`` (UNECE code) and
``EURange`` properties.  Values are SI, as the signals are.

An input's ``EURange`` is its Modbus register's range (one declared range per input,
:meth:`~pneumo.commissioning.regmap.RegisterMap.input`): a write outside it is answered
``BadOutOfRange`` and not applied, a value that is not a number ``BadTypeMismatch``.
``Outputs`` also has ``plant.faults``, the solver failures the server recovered from, and
``plant.fault``, the last one's message (:class:`~pneumo.commissioning.runtime.PlantRuntime`).

On a loopback address the server takes anonymous sessions; bound elsewhere it takes
only the user and password given in the environment variables
``PNEUMO_OPCUA_USER`` and ``PNEUMO_OPCUA_PASSWORD``, over Basic256Sha256 endpoints only
(:mod:`pneumo.commissioning.ua_security`).
"""

from __future__ import annotations

import asyncio
import logging
import os
from typing import Any

from asyncua import Server, ua
from asyncua.crypto.permission_rules import User, UserRole
from asyncua.server.user_managers import UserManager

from pneumo.commissioning.regmap import DISCRETE, FAULTS, INPUT
from pneumo.commissioning.runtime import PlantRuntime
from pneumo.commissioning.ua_security import APP_URI, Certificate, secure
from pneumo.errors import InputError
from pneumo.io.addresses import is_loopback

log = logging.getLogger("pneumo.commissioning")

NAMESPACE = "urn:pneumo:plant"
#: UNECE common codes of the units the signals carry (OPC UA Part 8 EUInformation)
UNECE = {"m": ("MTR", "metre"), "m/s": ("MTS", "metre per second"),
         "Pa": ("PAL", "pascal"), "K": ("KEL", "kelvin"), "N": ("NEW", "newton"),
         "s": ("SEC", "second"), "V": ("VLT", "volt"), "-": ("C62", "one")}
UNECE_URI = "http://www.opcfoundation.org/UA/units/un/cefact"
#: how often the server publishes outputs and takes written inputs [s]
SYNC_PERIOD = 0.005
USER_VAR, PASSWORD_VAR = "PNEUMO_OPCUA_USER", "PNEUMO_OPCUA_PASSWORD"


def _unece_id(code: str) -> int:
    """The numeric UnitId of a UNECE common code (OPC UA Part 8, 5.6.3)."""
    value = 0
    for ch in code:
        value = (value << 8) | ord(ch)
    return value


def check_credentials(host: str, port: int) -> None:
    """Refuse to serve OPC UA beyond loopback without a user and password."""
    if is_loopback(host):
        return
    if not (os.environ.get(USER_VAR) and os.environ.get(PASSWORD_VAR)):
        raise InputError("--opcua", f"{host}:{port}", f"a loopback address, or set {USER_VAR} "
                         f"and {PASSWORD_VAR}: anonymous OPC UA is served on loopback only")


class _PasswordUsers(UserManager):
    """asyncua's user manager: one user, one password, over a secured channel only."""

    def __init__(self, user: str, password: str):
        self.user, self.password = user, password

    def get_user(self, iserver: Any, username: str | None = None, password: str | None = None,
                 certificate: Any = None) -> User | None:
        # a channel without security has no client certificate: no login there, whatever
        # the client sent (no endpoint of the kind is offered beyond loopback)
        if not certificate:
            log.warning("refused an OPC UA login over a channel without security")
            return None
        if username == self.user and password == self.password:
            return User(role=UserRole.User)
        return None


def _variables(runtime: PlantRuntime) -> tuple[list[tuple[str, str, float, float, bool]],
                                                list[tuple[str, str, float, float, bool]]]:
    """(name, unit, low, high, boolean) of the inputs and of the outputs."""
    regmap = runtime.map
    inputs = []
    for name in runtime.plant.inputs:
        reg = regmap.input(name)
        if reg is not None:
            inputs.append((name, reg.unit, *reg.limits, reg.is_bit))
    outputs = [(r.name, r.unit, r.to_value(r.raw_min), r.to_value(r.raw_max), r.is_bit)
               for r in regmap.by_table[INPUT] + regmap.by_table[DISCRETE]
               if not r.name.startswith("plant.")]
    outputs.append(("plant.t", "s", 0.0, 4.2e6, False))
    return inputs, outputs


def _input_value(runtime: PlantRuntime, name: str) -> Any:
    """The value the input ``name`` holds now: the plant's, or its register's."""
    reg = runtime.map.input(name)
    assert reg is not None
    held = runtime.plant.held()
    if reg.is_bit:
        return bool(held.get(name, 0.0))
    if name in held:
        return float(held[name])
    k = runtime.map.by_table[reg.table].index(reg)
    return reg.to_value(reg.from_word(runtime.words[reg.table][k]))


def _guard_writes(server: Any, runtime: PlantRuntime, inputs: dict[Any, str]) -> None:
    """Refuse, with a Bad status to the client and nothing applied, every write of an input
    variable (node id -> input name in ``inputs``) outside its declared range."""
    service = server.iserver.attribute_service
    write = service.write

    async def guarded(params: ua.WriteParameters, user: User | None = None
                      ) -> list[ua.StatusCode]:
        results: list[ua.StatusCode | None] = [None] * len(params.NodesToWrite)
        passed = []
        for k, item in enumerate(params.NodesToWrite):
            name = inputs.get(item.NodeId)
            if name is not None and item.AttributeId == ua.AttributeIds.Value:
                value = item.Value.Value.Value if item.Value.Value is not None else None
                if isinstance(value, bool | int | float):
                    if runtime.check_input(name, float(value)) is not None:
                        results[k] = ua.StatusCode(ua.UInt32(ua.StatusCodes.BadOutOfRange))
                        continue
                else:
                    runtime.refuse(f"OPC UA {name} = {value!r}: a number")
                    results[k] = ua.StatusCode(ua.UInt32(ua.StatusCodes.BadTypeMismatch))
                    continue
            passed.append(k)
        if passed:
            chosen = ua.WriteParameters(NodesToWrite=[params.NodesToWrite[k] for k in passed])
            done = await (write(chosen) if user is None else write(chosen, user=user))
            for k, status in zip(passed, done, strict=True):
                results[k] = status
        return [status if status is not None else ua.StatusCode() for status in results]

    service.write = guarded


async def start_server(runtime: PlantRuntime, host: str, port: int,
                       certificate: Certificate | None = None) -> tuple[Any, str]:
    """Start the OPC UA server; returns it (``await it.stop()``) and its endpoint URL.

    Beyond loopback it serves Basic256Sha256 only, with ``certificate`` or a self-signed
    one made for the run (:mod:`pneumo.commissioning.ua_security`).
    """
    user, password = os.environ.get(USER_VAR), os.environ.get(PASSWORD_VAR)
    secured = not is_loopback(host)
    server = Server(user_manager=_PasswordUsers(user or "", password or "") if secured
                    else None)
    await server.init()
    url = f"opc.tcp://{host}:{port}/pneumo/"
    server.set_endpoint(url)
    server.set_server_name("pneumo plant")
    used: Certificate | None = None
    if secured:
        await server.set_application_uri(APP_URI)
        used = await secure(server, certificate)
    else:
        server.set_security_policy([ua.SecurityPolicyType.NoSecurity])
    server.set_identity_tokens([ua.UserNameIdentityToken] if secured
                               else [ua.AnonymousIdentityToken])
    idx = await server.register_namespace(NAMESPACE)
    plant = await server.nodes.objects.add_object(idx, "Plant")
    nodes: dict[str, Any] = {}
    kinds: dict[str, bool] = {}
    folders = {"Inputs": await plant.add_folder(idx, "Inputs"),
               "Outputs": await plant.add_folder(idx, "Outputs")}
    inputs, outputs = _variables(runtime)
    for folder, rows in (("Inputs", inputs), ("Outputs", outputs)):
        for name, unit, low, high, boolean in rows:
            value: Any = (_input_value(runtime, name) if folder == "Inputs"
                          else False if boolean else float(runtime.outputs.get(name, 0.0)))
            kind = ua.VariantType.Boolean if boolean else ua.VariantType.Double
            var = await folders[folder].add_variable(
                ua.NodeId(ua.String(name), ua.Int16(idx)), ua.QualifiedName(name, idx),
                ua.Variant(value, kind))
            code, text = UNECE.get(unit, UNECE["-"])
            await var.add_property(0, "EngineeringUnits", ua.EUInformation(
                NamespaceUri=UNECE_URI, UnitId=_unece_id(code),
                DisplayName=ua.LocalizedText(unit), Description=ua.LocalizedText(text)))
            await var.add_property(0, "EURange", ua.Range(Low=low, High=high))
            doc = runtime.plant.inputs.get(name) or runtime.plant.outputs.get(name)
            if doc is not None:
                await var.write_attribute(ua.AttributeIds.Description, ua.DataValue(
                    ua.Variant(ua.LocalizedText(doc.doc), ua.VariantType.LocalizedText)))
            if folder == "Inputs":
                await var.set_writable()
            nodes[name] = var
            kinds[name] = boolean
    for name, kind, text in ((FAULTS, ua.VariantType.UInt32, "solver failures while serving: "
                              "each time the plant went back to its last good state"),
                             ("plant.fault", ua.VariantType.String,
                              "the last solver failure, and the time the plant went back to")):
        var = await folders["Outputs"].add_variable(
            ua.NodeId(ua.String(name), ua.Int16(idx)), ua.QualifiedName(name, idx),
            ua.Variant(0 if kind == ua.VariantType.UInt32 else "", kind))
        await var.write_attribute(ua.AttributeIds.Description, ua.DataValue(
            ua.Variant(ua.LocalizedText(text), ua.VariantType.LocalizedText)))
        nodes[name] = var
    _guard_writes(server, runtime, {nodes[name].nodeid: name for name, *_ in inputs})
    await server.start()
    task = asyncio.create_task(_sync(runtime, server, inputs, outputs, nodes, kinds))

    class _Handle:
        async def stop(self) -> None:
            task.cancel()
            try:
                await server.stop()
            finally:
                if used is not None:
                    used.remove()

    return _Handle(), url


async def _sync(runtime: PlantRuntime, server: Any, inputs: list[Any], outputs: list[Any],
                nodes: dict[str, Any], kinds: dict[str, bool]) -> None:
    """Publish the outputs and take the inputs clients wrote, every :data:`SYNC_PERIOD`."""
    accepted = {name: await nodes[name].read_value() for name, *_ in inputs}
    reeds = {r.name: k for k, r in enumerate(runtime.map.by_table[DISCRETE])}
    faults = 0
    while True:
        await asyncio.sleep(SYNC_PERIOD)
        if runtime.faults != faults:
            # the plant went back to a snapshot: its inputs as they were then, the fault
            faults = runtime.faults
            for name, *_ in inputs:
                accepted[name] = _input_value(runtime, name)
                await nodes[name].write_value(ua.Variant(accepted[name], ua.VariantType(
                    ua.VariantType.Boolean if kinds[name] else ua.VariantType.Double)))
            await server.write_attribute_value(nodes[FAULTS].nodeid, ua.DataValue(
                ua.Variant(faults, ua.VariantType.UInt32)))
            await server.write_attribute_value(nodes["plant.fault"].nodeid, ua.DataValue(
                ua.Variant(runtime.last_fault, ua.VariantType.String)))
        written: dict[str, float] = {}
        for name, *_ in inputs:
            value = await nodes[name].read_value()
            if value != accepted[name]:
                try:
                    written[name] = float(value)
                except (TypeError, ValueError):
                    runtime.refuse(f"OPC UA {name} = {value!r}: a number")
                    await nodes[name].write_value(ua.Variant(accepted[name], ua.VariantType(
                        ua.VariantType.Boolean if kinds[name] else ua.VariantType.Double)))
        for name, value in written.items():
            # each variable is a write of its own: one refused leaves the others
            if runtime.set_inputs({name: value}) is None:
                runtime.requests += 1
                accepted[name] = bool(value) if kinds[name] else value
            else:
                kind = ua.VariantType.Boolean if kinds[name] else ua.VariantType.Double
                await nodes[name].write_value(ua.Variant(accepted[name], kind))
        with runtime.lock:
            out = dict(runtime.outputs)
            bits = list(runtime.words[DISCRETE])
        t = runtime.plant.t
        for name, *_ in outputs:
            if name == "plant.t":
                await server.write_attribute_value(nodes[name].nodeid, ua.DataValue(
                    ua.Variant(float(t), ua.VariantType.Double)))
            elif name in reeds:
                await server.write_attribute_value(nodes[name].nodeid, ua.DataValue(
                    ua.Variant(bool(bits[reeds[name]]), ua.VariantType.Boolean)))
            else:
                await server.write_attribute_value(nodes[name].nodeid, ua.DataValue(
                    ua.Variant(float(out[name]), ua.VariantType.Double)))

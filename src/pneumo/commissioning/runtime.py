"""The served plant: stepped at a fixed step, paced by the wall clock or by requests.

:class:`PlantRuntime` owns the plant and the register values.  A server (Modbus,
OPC UA) reads and writes registers through it from its own thread; in real-time
mode a pacing thread advances the plant one fixed step at each tick of the wall
clock (scaled by the speed factor) and records how late each step started (the
jitter) and how many finished after the next one was due (overruns).  In lockstep
mode there is no thread: the server calls :meth:`PlantRuntime.step_once` after each
request it answers.

A step the solver cannot take does not end the serving: the plant goes back to its
last good snapshot (taken before every step that changes an input, and every
:data:`SNAPSHOT_EVERY` steps), with the inputs it held then; the failure is logged,
counted in :attr:`PlantRuntime.faults` (the input register ``plant.faults``, the OPC
UA variables ``plant.faults`` and ``plant.fault``) and serving goes on.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pneumo.circuit import network as nw
from pneumo.commissioning.regmap import (
    COIL,
    DISCRETE,
    FAULTS,
    HOLDING,
    INPUT,
    REED_BAND,
    RegisterMap,
)
from pneumo.errors import PneumoError

log = logging.getLogger("pneumo.commissioning")

#: the speed factors allowed (plant seconds per wall-clock second)
SPEED_RANGE = (0.1, 10.0)
#: behind the wall clock by more than this [s], the plant gives up catching up
RESYNC_AFTER = 0.2
#: the record of the plant is dropped after this much plant time [s] (the server
#: runs for hours; :meth:`Plant.discard_record`)
RECORD_SPAN = 10.0
#: steps between the snapshots a solver failure goes back to (with no new inputs)
SNAPSHOT_EVERY = 100


@dataclass(frozen=True)
class Refusal:
    """A refused write: ``kind`` is ``address`` (outside the map) or ``value``."""

    kind: str
    reason: str


class StepStats:
    """Timing of the paced steps: lateness of each start (jitter), compute time, overruns.

    The percentiles are over the last :attr:`WINDOW` steps (17 minutes at 1 ms: a
    server runs for hours in bounded memory); the maxima and counts over the whole run.
    """

    WINDOW = 1 << 20

    def __init__(self) -> None:
        self.count = 0
        self.overruns = 0
        self.resyncs = 0
        self._late = np.zeros(self.WINDOW)
        self._compute = np.zeros(self.WINDOW)
        self._max = [0.0, 0.0]

    def add(self, lateness: float, compute: float) -> None:
        """Record one step: how late it started and how long it took [s]."""
        k = self.count % self.WINDOW
        self._late[k] = lateness
        self._compute[k] = compute
        self._max[0] = max(self._max[0], lateness)
        self._max[1] = max(self._max[1], compute)
        self.count += 1

    def summary(self) -> dict[str, float]:
        """p50, p99 and max of the step jitter and compute time [s], and the counts."""
        out: dict[str, float] = {"steps": float(self.count), "overruns": float(self.overruns),
                                 "resyncs": float(self.resyncs)}
        n = min(self.count, self.WINDOW)
        for key, data, top in (("jitter", self._late, self._max[0]),
                               ("compute", self._compute, self._max[1])):
            arr = data[:n] if n else np.zeros(1)
            out[f"{key}_p50"] = float(np.percentile(arr, 50))
            out[f"{key}_p99"] = float(np.percentile(arr, 99))
            out[f"{key}_max"] = top
        return out


class PlantRuntime:
    """A plant stepped at ``step`` [s] with its registers, shared by the servers.

    Parameters
    ----------
    plant : Plant
        The plant (``sim.plant(follow_schedule=False)``).
    regmap : RegisterMap
        Its register map.
    step : float
        The fixed step [s].
    speed : float
        Plant seconds per wall-clock second (0.1 to 10).
    lockstep : bool
        Advance one step per request instead of with the wall clock.
    """

    def __init__(self, plant: Any, regmap: RegisterMap, step: float = 1e-3,
                 speed: float = 1.0, lockstep: bool = False):
        self.plant = plant
        self.map = regmap
        self.step = step
        self.speed = speed
        self.lockstep = lockstep
        self.lock = threading.Lock()
        self.stats = StepStats()
        self.refusals = 0
        self.requests = 0
        self.connections = 0
        #: solver failures while serving, the last one's message
        self.faults = 0
        self.last_fault = ""
        self._pending: dict[str, float] = {}
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._record_from = 0.0
        self._listeners: list[Callable[[], None]] = []
        #: a plant stepped scan by scan (:class:`~pneumo.commissioning.sensed.SensedPlant`):
        #: in lockstep a read of the input registers starts the next scan
        self.scanned = bool(getattr(plant, "scanned", False))
        self._plant_map = RegisterMap([r for r in regmap.registers if r.name != FAULTS],
                                      regmap.title)
        self._sampled = False
        net = plant.net
        self._strokes = {c: float(net.cyl_f[i, nw.CF_STROKE]) for i, c in enumerate(net.cyl_names)}
        self.words: dict[str, list[int]] = {t: [0] * len(regs)
                                            for t, regs in regmap.by_table.items()}
        self._encode_inputs()
        # the first step loads the compiled kernel (hundreds of ms): take it before serving
        snap = plant.snapshot()
        plant.step(step)
        plant.restore(snap)
        self._good = plant.snapshot()
        self._since_good = 0
        self.outputs: dict[str, float] = plant.read()
        self._encode(self.outputs)

    def _encode_inputs(self) -> None:
        """The coils and holding registers from the inputs the plant holds."""
        plant, regmap = self.plant, self.map
        held = plant.held()
        for k, reg in enumerate(regmap.by_table[COIL]):
            self.words[COIL][k] = reg.to_raw(held.get(reg.name, 0.0))
        for k, reg in enumerate(regmap.by_table[HOLDING]):
            value = held.get(reg.name, _initial_opening(plant, reg.name))
            self.words[HOLDING][k] = reg.word(reg.to_raw(value))

    # ------------------------------------------------------------------ registers
    def read(self, table: str, address: int, count: int) -> list[int] | None:
        """``count`` words (or bits) of ``table`` from ``address``; None if out of the map."""
        words = self.words[table]
        if address < 0 or count < 1 or address + count > len(words):
            self.refuse(f"read of {count} {table}(s) from address {address}: the map has "
                        f"{len(words)} (addresses 0 to {len(words) - 1})")
            return None
        if table == INPUT and self.lockstep and self.scanned:
            # the sample instant: the coils written since the last read act from the
            # last instant on, and the plant advances one scan to this one
            if self._sampled and not self.stopped:
                self.step_once()
            self._sampled = True
        with self.lock:
            return list(self.words[table][address:address + count])

    def write(self, table: str, address: int, values: list[int]) -> Refusal | None:
        """Write words (or bits) to ``table``; why, when refused (nothing is applied)."""
        regs = self.map.by_table[table]
        if table not in (COIL, HOLDING):
            return Refusal("address", self.refuse(f"write to the {table}s: they are read-only"))
        if address < 0 or not values or address + len(values) > len(regs):
            return Refusal("address", self.refuse(
                f"write of {len(values)} {table}(s) at address {address}: the map has "
                f"{len(regs)} (addresses 0 to {len(regs) - 1})"))
        inputs: dict[str, float] = {}
        for k, word in enumerate(values):
            reg = regs[address + k]
            raw = int(bool(word)) if reg.is_bit else reg.from_word(int(word))
            if not reg.raw_min <= raw <= reg.raw_max:
                return Refusal("value", self.refuse(
                    f"{table} {address + k} ({reg.name}) = {raw}: allowed {reg.raw_min} to "
                    f"{reg.raw_max} ({reg.range_text})"))
            inputs[reg.name] = reg.to_value(raw)
        with self.lock:
            for k, word in enumerate(values):
                reg = regs[address + k]
                self.words[table][address + k] = (int(bool(word)) if reg.is_bit
                                                  else int(word) & 0xFFFF)
            self._pending.update(inputs)
        return None

    def check_input(self, name: str, value: float) -> str | None:
        """Why the plant input ``name`` may not take ``value`` (refused: counted and logged),
        or None: the range of its register (:meth:`RegisterMap.input`), over every
        protocol."""
        reg = self.map.input(name)
        if name not in self.plant.inputs or reg is None:
            return self.refuse(f"{name}: not an input of this plant")
        lo, hi = reg.limits
        if not (math.isfinite(value) and lo <= value <= hi):
            return self.refuse(f"{name} = {value:g}: allowed {reg.range_text}, as over "
                               f"Modbus ({reg.table} {reg.address})")
        return None

    def set_inputs(self, inputs: Mapping[str, float]) -> str | None:
        """Set plant inputs by name in engineering units (the OPC UA path); the reason
        when refused (nothing is applied)."""
        for name, value in inputs.items():
            refusal = self.check_input(name, value)
            if refusal is not None:
                return refusal
        with self.lock:
            for name, value in inputs.items():
                reg = self.map.input(name)
                assert reg is not None  # checked above
                k = self.map.by_table[reg.table].index(reg)
                self.words[reg.table][k] = reg.word(reg.to_raw(value))
            self._pending.update(inputs)
        return None

    def refuse(self, reason: str) -> str:
        """Count and log a refused request; returns the reason."""
        self.refusals += 1
        log.warning("refused (%d so far): %s", self.refusals, reason)
        return reason

    def _encode(self, out: Mapping[str, float]) -> None:
        t = self.plant.t
        words = self.words
        if self.scanned:
            # the plant publishes its own counts; the fault count (the last register) is ours
            words[INPUT], words[DISCRETE] = self.plant.encode(self._plant_map)
            words[INPUT].append(min(self.faults, 0xFFFF))
            return
        for k, reg in enumerate(self.map.by_table[INPUT]):
            if reg.name == FAULTS:
                words[INPUT][k] = min(self.faults, 0xFFFF)
            elif reg.name == "plant.t_ms.hi":
                words[INPUT][k] = (round(t * 1e3) >> 16) & 0xFFFF
            elif reg.name == "plant.t_ms.lo":
                words[INPUT][k] = round(t * 1e3) & 0xFFFF
            else:
                words[INPUT][k] = reg.word(reg.to_raw(out[reg.name]))
        for k, reg in enumerate(self.map.by_table[DISCRETE]):
            cyl, _, end = reg.name.rpartition(".")
            x = out[f"{cyl}.x"]
            on = x <= REED_BAND if end == "retracted" else x >= self._strokes[cyl] - REED_BAND
            words[DISCRETE][k] = int(on)

    # ------------------------------------------------------------------ stepping
    def on_step(self, listener: Callable[[], None]) -> None:
        """Call ``listener`` (no arguments, any thread) after every step."""
        self._listeners.append(listener)

    def step_once(self) -> None:
        """Apply the inputs written since the last step and advance one step; back to the
        last good snapshot if the solver fails (see the module)."""
        with self.lock:
            pending, self._pending = self._pending, {}
        held = self.plant.held() if pending else {}
        # a PLC writes its coils every scan: only a change is worth a snapshot
        if any(held.get(k) != v for k, v in pending.items()) \
                or self._since_good >= SNAPSHOT_EVERY:
            self._good = self.plant.snapshot()
            self._since_good = 0
        try:
            out = self.plant.step(self.step, pending)
        except PneumoError as exc:
            self._recover(exc)
            return
        self._since_good += 1
        if self.plant.t - self._record_from > RECORD_SPAN:
            self.plant.discard_record()
            self._record_from = self.plant.t
        with self.lock:
            self.outputs = out
            self._encode(out)
        for listener in self._listeners:
            listener()

    def _recover(self, exc: PneumoError) -> None:
        """Back to the last good snapshot after a failed step: its state and inputs, its
        registers; the failure counted and logged."""
        t_failed = self.plant.t
        self.plant.restore(self._good)
        self._since_good = 0
        out = self.plant.read()
        with self.lock:
            self.faults += 1
            self.last_fault = (f"the solver failed at t = {t_failed:.6g} s ({exc}); the plant "
                               f"went back to t = {self.plant.t:.6g} s with the inputs it "
                               "held then")
            self._pending.clear()
            self._encode_inputs()
            self.outputs = out
            self._encode(out)
        log.error("fault %d: %s; serving goes on", self.faults, self.last_fault)
        for listener in self._listeners:
            listener()

    def start(self) -> None:
        """Start the pacing thread (real-time mode)."""
        if self.lockstep:
            return
        self._thread = threading.Thread(target=self._pace, name="pneumo-plant", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the pacing thread."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)

    @property
    def stopped(self) -> bool:
        """The plant was asked to stop."""
        return self._stop.is_set()

    def _pace(self) -> None:
        period = self.step / self.speed
        clock = time.perf_counter
        origin = clock()
        k = 0
        stats = self.stats
        while not self._stop.is_set():
            due = origin + k * period
            now = clock()
            if due - now > 4e-4:
                time.sleep(due - now - 3e-4)
            while clock() < due:
                time.sleep(0)
            start = clock()
            self.step_once()
            end = clock()
            stats.add(start - due, end - start)
            k += 1
            if end > origin + k * period:
                stats.overruns += 1
                if end - (origin + k * period) > RESYNC_AFTER:
                    # too far behind to catch up: the plant slips against the wall clock
                    stats.resyncs += 1
                    origin, k = end, 0

    def report(self) -> str:
        """What the run did, in a few lines (printed when the server stops)."""
        s = self.stats.summary()
        lines = [f"plant time {self.plant.t:.3f} s; {self.requests} requests, "
                 f"{self.connections} connections, {self.refusals} refused, "
                 f"{self.faults} solver failures (restored)"]
        if self.lockstep:
            per = "read of the input registers" if self.scanned else "request"
            lines.append(f"lockstep: {int(self.plant.t / self.step + 0.5)} steps of "
                         f"{self.step * 1e3:g} ms, one per {per}")
        else:
            lines.append(
                f"{int(s['steps'])} steps of {self.step * 1e3:g} ms at {self.speed:g}x: "
                f"{int(s['overruns'])} overruns, {int(s['resyncs'])} resyncs; jitter p50 "
                f"{s['jitter_p50'] * 1e6:.0f} us, p99 {s['jitter_p99'] * 1e6:.0f} us, max "
                f"{s['jitter_max'] * 1e6:.0f} us; step compute p50 "
                f"{s['compute_p50'] * 1e6:.0f} us, max {s['compute_max'] * 1e6:.0f} us")
        return "\n".join(lines)


def _initial_opening(plant: Any, name: str) -> float:
    """The opening a path has in its valve's initial position (1 or 0)."""
    if not name.endswith(".opening"):
        return 0.0
    valve_name, path = name.removesuffix(".opening").split(".", 1)
    valve = plant.valves[valve_name]
    position = plant._state.solenoids[valve_name].position
    return 1.0 if path in valve.positions[position] else 0.0

"""Registers (part of `ModuleGroup`): read and write transactions with retries, the group's
configuration checked by reading it back, what each module has (v1.1), and node ids assigned
by serial number."""

from __future__ import annotations

import time
from typing import Iterable, Mapping, Sequence

import numpy as np

from ..protocol import (
    CONFIG_REQ, ID_ASSIGN, MAX_NODE, ConfigOp, ConfigStatus, Register, Sensor, register,
)
from ..records import Capabilities
from .errors import ConfigError, DriverError


class Configuration:
    """Mixed into ModuleGroup (sea_modules.driver.group), whose state it shares."""

    def _transact(self, requests: list[tuple[int, ConfigOp, Register, float]],
                  timeout: float | None) -> list[dict]:
        """Send CONFIG_REQs (at most one per node and register) and wait for every answer.
        Requests still unanswered at the timeout are sent again, `config_retries` times (reads
        and writes of a value are idempotent, so a lost answer is safe to ask for again)."""
        self._check_alive()
        keys = [(node, reg.address) for node, _, reg, _ in requests]
        if len(set(keys)) != len(keys):
            raise ValueError("one request per node and register at a time")
        with self._lock:
            for k in keys:
                self._config_rsp.pop(k, None)
        wait = self.config_timeout if timeout is None else timeout
        pending = list(zip(requests, keys))
        for attempt in range(self.config_retries + 1):
            if attempt:
                with self._lock:
                    self._counters.config_retries += len(pending)
            self._send_frames([(CONFIG_REQ.frame_id(node),
                                CONFIG_REQ.encode(op=int(op), register=reg.address,
                                                  **{reg.name: value}))
                               for (node, op, reg, value), _ in pending])
            deadline = time.perf_counter() + wait
            with self._cond:
                if self._wait(lambda: all(k in self._config_rsp for _, k in pending), deadline):
                    return [self._config_rsp.pop(k) for k in keys]
                pending = [(r, k) for r, k in pending if k not in self._config_rsp]
            self._check_alive()
        (node, _, reg, _), _ = pending[0]
        raise ConfigError(node, reg, f"no CONFIG_RSP within {wait} s, "
                          f"{self.config_retries + 1} attempt(s)")

    @staticmethod
    def _check_rsp(node: int, reg: Register, rsp: dict, what: str) -> float:
        status = ConfigStatus(rsp["status"])
        if status != ConfigStatus.OK:
            raise ConfigError(node, reg, f"{what} refused: {status.name}", status)
        return rsp[reg.name]

    def read(self, node: int, reg: str | int | Register, *, timeout: float | None = None) -> float:
        """Read one register of one module."""
        return self.read_all(reg, [node], timeout=timeout)[node]

    def read_all(self, reg: str | int | Register, nodes: Iterable[int] | None = None, *,
                 timeout: float | None = None) -> dict[int, float]:
        """Read one register of every module (pipelined: all requests, then all answers)."""
        reg = register(reg)
        targets = self._targets(nodes)
        rsps = self._transact([(n, ConfigOp.READ, reg, 0) for n in targets], timeout)
        return {n: self._check_rsp(n, reg, r, "read") for n, r in zip(targets, rsps)}

    def write(self, node: int, reg: str | int | Register, value: float, *, verify: bool = True,
              timeout: float | None = None) -> float:
        """Write one register of one module; returns the value it holds (read back)."""
        return self.configure({register(reg).name: value}, [node], verify=verify,
                              timeout=timeout)[node][register(reg).name]

    def configure(self, values: Mapping[str, float | Sequence[float]],
                  nodes: Iterable[int] | None = None, *, verify: bool = True,
                  timeout: float | None = None) -> dict[int, dict[str, float]]:
        """Write registers on many modules (a value, or one per node), then read each back.

        Modules accept writes only while DISABLED. Raises ConfigError naming the module, the
        register and the reason (refusal, no answer, or a read-back that differs).
        """
        targets = self._targets(nodes)
        plan: list[tuple[int, Register, float]] = []
        for name, value in values.items():
            reg = register(name)
            if not reg.writable:
                raise ConfigError(targets[0], reg, "read-only register")
            per_node = np.broadcast_to(np.asarray(value, dtype=float), (len(targets),))
            for node, v in zip(targets, per_node):
                reg.check(float(v))
                plan.append((node, reg, float(v)))
        result: dict[int, dict[str, float]] = {n: {} for n in targets}
        rsps = self._transact([(n, ConfigOp.WRITE, r, v) for n, r, v in plan], timeout)
        for (node, reg, v), rsp in zip(plan, rsps):
            result[node][reg.name] = self._check_rsp(node, reg, rsp, f"write of {v:g}")
        if verify:
            rsps = self._transact([(n, ConfigOp.READ, r, 0) for n, r, _ in plan], timeout)
            for (node, reg, v), rsp in zip(plan, rsps):
                held = self._check_rsp(node, reg, rsp, "read-back")
                if held != reg.quantise(v):
                    raise ConfigError(node, reg, f"wrote {v:g}, read back {held:g}")
                result[node][reg.name] = held
        self._schedule(result)
        return result

    def _schedule(self, held: dict[int, dict[str, float]]) -> None:
        """Keep the IMU frames' schedule that a configuration set (`imu_divider`, per node)."""
        with self._lock:
            for node, values in held.items():
                if "imu_divider" in values:
                    self._imu_divider[self._index[node]] = int(values["imu_divider"])

    def capabilities(self, nodes: Iterable[int] | None = None, *,
                     timeout: float | None = None) -> dict[int, Capabilities]:
        """What each module has: its protocol's minor version and optional sensors, read from
        the v1.1 registers `protocol_minor` and `sensors`. A v1.0 module refuses both as
        unknown: minor 0, no sensors."""
        targets = self._targets(nodes)
        regs = (register("protocol_minor"), register("sensors"))
        rsps = self._transact([(n, ConfigOp.READ, r, 0) for r in regs for n in targets], timeout)
        out = {}
        for k, node in enumerate(targets):
            got = []
            for j, reg in enumerate(regs):
                rsp = rsps[j * len(targets) + k]
                if ConfigStatus(rsp["status"]) == ConfigStatus.UNKNOWN_REGISTER:
                    got.append(0)
                else:
                    got.append(int(self._check_rsp(node, reg, rsp, "read")))
            out[node] = Capabilities(got[0], Sensor(got[1]))
        return out

    def assign_id(self, serial: int, node: int, *, timeout: float | None = None) -> int:
        """Give the module with serial number `serial` the node id `node` (ID_ASSIGN); returns
        its previous id. Modules accept it only while DISABLED: a DriverError names the
        refusal, or says that no module answered. The module need not be in this group: addressed
        by serial, it can be renumbered even when two modules share an id. Checking that
        `node` is free is the caller's business (`sea bus set-id` does it)."""
        if not 0 <= serial <= 0xFFFFFFFF or not 1 <= node <= MAX_NODE:
            raise ValueError(f"serial must be a u32 and node 1..{MAX_NODE}, got {serial:#x}, "
                             f"{node}")
        self._check_alive()
        with self._lock:
            self._id_rsp.pop(serial, None)
        self._send(ID_ASSIGN.frame_id(), ID_ASSIGN.encode(serial=serial, node=node))
        wait = self.config_timeout if timeout is None else timeout
        with self._cond:
            if not self._wait(lambda: serial in self._id_rsp, time.perf_counter() + wait):
                raise DriverError(f"no module with serial {serial:#x} answered ID_ASSIGN "
                                  f"within {wait} s")
            rsp = self._id_rsp.pop(serial)
        status = ConfigStatus(rsp["status"])
        if status != ConfigStatus.OK:
            raise DriverError(f"module {serial:#x} (node {rsp['previous']}) refused the new id "
                              f"{node}: {status.name} (it must be DISABLED)")
        if rsp["node"] != node:
            raise DriverError(f"module {serial:#x} answered from node {rsp['node']}, not {node}")
        return rsp["previous"]

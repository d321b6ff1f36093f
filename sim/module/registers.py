"""What a module does with CONFIG_REQ (part of `sim.module.firmware.ModuleFirmware`): reads
and writes of its registers, answered with CONFIG_RSP; writes only while DISABLED. A v1.0
module knows none of the v1.1 registers, and one without an IMU holds imu_divider at 0."""

from __future__ import annotations

from sea_modules.protocol import CONFIG_REQ, CONFIG_RSP, ConfigOp, ConfigStatus, State
from sea_modules.protocol.registers import BY_ADDRESS


class Registers:
    """Mixed into ModuleFirmware: uses its `config`, `state`, `minor`, `has_imu`, counters
    and `send`."""

    def _on_config(self, i: int, data: bytes) -> None:
        head = CONFIG_REQ.head(data) if len(data) == CONFIG_REQ.length else {}
        if head.get("op") not in (int(ConfigOp.READ), int(ConfigOp.WRITE)):
            self.frames_invalid[i] += 1
            return
        self.frames_received[i] += 1
        op, address = head["op"], head["register"]
        reg = BY_ADDRESS.get(address)
        if reg is None or reg.since > self.minor[i]:  # a v1.0 module knows no v1.1 register
            return self._config_reply(i, ConfigStatus.UNKNOWN_REGISTER, address, None)
        status = ConfigStatus.OK
        if op == ConfigOp.WRITE:
            raw = CONFIG_REQ.decode_raw(data)[1][2]
            if not reg.writable:
                status = ConfigStatus.READ_ONLY
            elif self.state[i] != int(State.DISABLED):
                status = ConfigStatus.WRONG_STATE
            elif not reg.field.valid(raw) or (reg.name == "imu_divider" and raw
                                              and not self.has_imu[i]):
                status = ConfigStatus.OUT_OF_RANGE
            else:
                self.config[reg.name][i] = reg.field.to_physical(raw)
        self._config_reply(i, status, address, reg)

    def _register_value(self, i: int, name: str) -> float:
        counters = {"frames_received": self.frames_received, "frames_invalid": self.frames_invalid,
                    "watchdog_trips": self.watchdog_trips,
                    "commands_refused": self.commands_refused}
        return float(counters[name][i]) if name in counters else float(self.config[name][i])

    def _config_reply(self, i: int, status: ConfigStatus, address: int, reg) -> None:
        fid = CONFIG_RSP.frame_id(int(self.nodes[i]))
        if reg is None:  # unknown to this module (the table may know it: a v1.1 register)
            known = BY_ADDRESS.get(address)
            value = {known.name: 0} if known is not None else {"value_raw": 0}
            payload = CONFIG_RSP.encode(status=int(status), register=address, **value)
        else:
            value = self._register_value(i, reg.name)
            payload = CONFIG_RSP.encode(status=int(status), register=address,
                                        **{reg.name: value})
        self.send(fid, payload)

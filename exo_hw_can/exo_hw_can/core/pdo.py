"""PDO layouts: which object dictionary entries a PDO carries, and their packing (no rclpy).

The layout is configured on the device by SDO (0x1400/0x1600 for RPDOs, 0x1800/0x1A00 for TPDOs, through the
canopen library) and packed/parsed on the hot path with one precompiled ``struct`` per PDO, directly on
python-can frames (canopen's PDO callbacks drop frames at high rates, canopen#326).
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

from canopen.objectdictionary import ObjectDictionary, datatypes

#: struct code of each CANopen basic data type a PDO may carry.
STRUCT_CODE: dict[int, str] = {
    datatypes.BOOLEAN: "?", datatypes.INTEGER8: "b", datatypes.UNSIGNED8: "B", datatypes.INTEGER16: "h",
    datatypes.UNSIGNED16: "H", datatypes.INTEGER32: "i", datatypes.UNSIGNED32: "I", datatypes.REAL32: "f",
}

#: object names used in the configuration -> (index, subindex). Drive objects (CiA 402 + strain gauge) and the
#: sensor hub's objects (config/eds/exo_sensor_hub.eds).
OBJECTS: dict[str, tuple[int, int]] = {
    "controlword": (0x6040, 0), "statusword": (0x6041, 0), "mode_display": (0x6061, 0),
    "position": (0x6064, 0), "velocity": (0x606C, 0), "target_torque": (0x6071, 0), "torque": (0x6077, 0),
    "link_torque": (0x2100, 0), "error_register": (0x1001, 0), "error_code": (0x603F, 0),
    "pitch": (0x2200, 0), "pitch_rate": (0x2201, 0),
    "left_fx": (0x2210, 0), "left_fy": (0x2211, 0), "right_fx": (0x2212, 0), "right_fy": (0x2213, 0),
}

#: COB-ID base of the predefined connection set, per PDO kind and number (1-based).
TPDO_BASE = (0x180, 0x280, 0x380, 0x480)
RPDO_BASE = (0x200, 0x300, 0x400, 0x500)
PDO_NOT_VALID = 0x80000000


class PdoConfigError(ValueError):
    """A PDO layout that the device or the bridge cannot use."""


def parse_object(spec: str, where: str = "PDO") -> tuple[str, int, int]:
    """``name`` (see OBJECTS) or ``name@0xIIII[:SS]`` (the same role at another index, e.g. a vendor's object
    for the strain gauge: ``link_torque@0x2205``) -> (name, index, subindex)."""
    name, _, at = str(spec).partition("@")
    if name not in OBJECTS:
        raise PdoConfigError(f"{where}: unknown object '{name}' (known: {', '.join(OBJECTS)})")
    if not at:
        return (name, *OBJECTS[name])
    idx, _, sub = at.partition(":")
    try:
        index, subindex = int(idx, 16 if idx.lower().startswith("0x") else 10), int(sub or "0", 0)
    except ValueError:
        raise PdoConfigError(f"{where}: bad object address '{at}' in '{spec}' (use 0xIIII or 0xIIII:SS)") from None
    if not (0x1000 <= index <= 0xFFFF and 0 <= subindex <= 0xFF):
        raise PdoConfigError(f"{where}: object address '{at}' out of range")
    return name, index, subindex


@dataclass(frozen=True, slots=True)
class PdoEntry:
    name: str
    index: int
    subindex: int
    code: str               # struct code

    @property
    def bits(self) -> int:
        return 8 * struct.calcsize("<" + self.code)

    @property
    def map_value(self) -> int:
        """Value of a 0x16xx/0x1Axx mapping entry: index << 16 | subindex << 8 | length in bits."""
        return self.index << 16 | self.subindex << 8 | self.bits


@dataclass(frozen=True)
class PdoLayout:
    """One PDO: direction, number (1..4), entries in frame order, transmission type (1..240 = every n-th SYNC)."""

    kind: str                        # "tpdo" (device -> bridge) or "rpdo" (bridge -> device)
    number: int
    entries: tuple[PdoEntry, ...]
    trans_type: int = 1
    _struct: struct.Struct = field(init=False, repr=False, compare=False)
    _names: tuple[str, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.kind not in ("tpdo", "rpdo"):
            raise PdoConfigError(f"PDO kind must be 'tpdo' or 'rpdo', got {self.kind!r}")
        if not 1 <= self.number <= 4:
            raise PdoConfigError(f"{self.kind}{self.number}: PDO number must be 1..4")
        if not self.entries or len(self.entries) > 8:
            raise PdoConfigError(f"{self.kind}{self.number}: needs 1..8 mapped objects, has {len(self.entries)}")
        if not 1 <= self.trans_type <= 240:
            raise PdoConfigError(f"{self.kind}{self.number}: transmission type must be 1..240 (synchronous)")
        s = struct.Struct("<" + "".join(e.code for e in self.entries))
        if s.size > 8:
            raise PdoConfigError(f"{self.kind}{self.number}: {s.size} bytes do not fit a CAN frame (max 8)")
        object.__setattr__(self, "_struct", s)
        object.__setattr__(self, "_names", tuple(e.name for e in self.entries))

    @property
    def size(self) -> int:
        return self._struct.size

    @property
    def names(self) -> tuple[str, ...]:
        return self._names

    @property
    def comm_index(self) -> int:
        return (0x1800 if self.kind == "tpdo" else 0x1400) + self.number - 1

    @property
    def map_index(self) -> int:
        return (0x1A00 if self.kind == "tpdo" else 0x1600) + self.number - 1

    def cob_id(self, node_id: int) -> int:
        return (TPDO_BASE if self.kind == "tpdo" else RPDO_BASE)[self.number - 1] + node_id

    def pack(self, *values: int) -> bytes:
        return self._struct.pack(*values)

    def unpack(self, data: bytes) -> tuple:
        if len(data) != self._struct.size:
            raise PdoConfigError(f"{self.kind}{self.number}: frame of {len(data)} bytes, layout has {self.size}")
        return self._struct.unpack(data)

    def index_of(self, name: str) -> int:
        return self.names.index(name)

    @staticmethod
    def from_names(kind: str, number: int, names: list[str] | tuple[str, ...], od: ObjectDictionary,
                   trans_type: int = 1) -> "PdoLayout":
        """Build a layout from object names (see OBJECTS); data types come from the device's EDS."""
        entries = []
        for spec in names:
            name, index, sub = parse_object(spec, f"{kind}{number}")
            if index not in od:
                raise PdoConfigError(f"{kind}{number}: object '{name}' 0x{index:04X} is not in the EDS")
            var = od[index] if sub == 0 and not hasattr(od[index], "subindices") else od[index][sub]
            if var.data_type not in STRUCT_CODE:
                raise PdoConfigError(f"{kind}{number}: object '{name}' has a data type PDOs here cannot carry")
            if not getattr(var, "pdo_mappable", True):
                raise PdoConfigError(f"{kind}{number}: object '{name}' 0x{index:04X} is not PDO-mappable in the EDS")
            entries.append(PdoEntry(name, index, sub, STRUCT_CODE[var.data_type]))
        return PdoLayout(kind, number, tuple(entries), trans_type)

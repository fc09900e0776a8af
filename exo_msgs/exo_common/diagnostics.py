"""diagnostic_msgs helpers shared by every node: one status per message, levels as plain ints."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue


def _level(v) -> int:
    return int.from_bytes(v, "little") if isinstance(v, bytes) else int(v)


LEVEL_OK = _level(DiagnosticStatus.OK)
LEVEL_WARN = _level(DiagnosticStatus.WARN)
LEVEL_ERROR = _level(DiagnosticStatus.ERROR)
LEVEL_STALE = _level(DiagnosticStatus.STALE)


def level_of(status: DiagnosticStatus) -> int:
    """The level of a received status as an int (rclpy gives diagnostic_msgs' byte as bytes)."""
    return _level(status.level)


def diagnostics_msg(stamp, name: str, level: int, message: str, values: dict[str, object],
                    hardware_id: str = "exo") -> DiagnosticArray:
    arr = DiagnosticArray()
    arr.header.stamp = stamp
    st = DiagnosticStatus()
    st.level = bytes([level])  # diagnostic_msgs: byte
    st.name = name
    st.hardware_id = hardware_id
    st.message = message
    st.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    arr.status = [st]
    return arr

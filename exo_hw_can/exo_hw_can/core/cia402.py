"""CiA 402 drive state machine: decoding the statusword, and the controlword that moves a drive towards the
wanted state, decided from what the drive REPORTS (never from what was commanded). Also the drive-side state
machine used by the emulator. No rclpy."""

from __future__ import annotations

from enum import IntEnum


class State(IntEnum):
    """Values match exo_msgs/DriveState.cia402_state."""

    NOT_READY = 0
    SWITCH_ON_DISABLED = 1
    READY_TO_SWITCH_ON = 2
    SWITCHED_ON = 3
    OPERATION_ENABLED = 4
    QUICK_STOP_ACTIVE = 5
    FAULT_REACTION_ACTIVE = 6
    FAULT = 7
    UNKNOWN = 255


# statusword bits (CiA 402 §6.2)
SW_READY_TO_SWITCH_ON = 0x0001
SW_SWITCHED_ON = 0x0002
SW_OPERATION_ENABLED = 0x0004
SW_FAULT = 0x0008
SW_VOLTAGE_ENABLED = 0x0010
SW_QUICK_STOP = 0x0020          # 0 = quick stop active
SW_SWITCH_ON_DISABLED = 0x0040
SW_WARNING = 0x0080
SW_REMOTE = 0x0200
SW_TARGET_REACHED = 0x0400

# (mask, value, state), CiA 402 Table 30
_DECODE: tuple[tuple[int, int, State], ...] = (
    (0x004F, 0x0000, State.NOT_READY),
    (0x004F, 0x0040, State.SWITCH_ON_DISABLED),
    (0x006F, 0x0021, State.READY_TO_SWITCH_ON),
    (0x006F, 0x0023, State.SWITCHED_ON),
    (0x006F, 0x0027, State.OPERATION_ENABLED),
    (0x006F, 0x0007, State.QUICK_STOP_ACTIVE),
    (0x004F, 0x000F, State.FAULT_REACTION_ACTIVE),
    (0x004F, 0x0008, State.FAULT),
)

# controlword commands (CiA 402 Table 27; bits: 0 switch on, 1 enable voltage, 2 quick stop (0 = active),
# 3 enable operation, 7 fault reset)
CW_DISABLE_VOLTAGE = 0x0000
CW_QUICK_STOP = 0x0002
CW_SHUTDOWN = 0x0006
CW_SWITCH_ON = 0x0007
CW_ENABLE_OPERATION = 0x000F
CW_FAULT_RESET = 0x0080

MODE_CYCLIC_SYNC_TORQUE = 10    # 0x6060 value for cyclic synchronous torque (CST)

FAULT_STATES = (State.FAULT, State.FAULT_REACTION_ACTIVE)


def decode(statusword: int) -> State:
    """The CiA 402 state a statusword reports."""
    for mask, value, state in _DECODE:
        if statusword & mask == value:
            return state
    return State.UNKNOWN


def enable_step(state: State, fault_reset: bool = False, previous_cw: int = 0) -> int:
    """Controlword that moves a drive from the REPORTED ``state`` one transition towards OPERATION ENABLED.

    A drive in FAULT is only reset when ``fault_reset`` is set (fault reset is explicit, never automatic): the
    fault reset bit acts on its rising edge, so it alternates with 0 based on ``previous_cw``.
    """
    if state in FAULT_STATES:
        if not fault_reset or state == State.FAULT_REACTION_ACTIVE:
            return CW_DISABLE_VOLTAGE
        return CW_DISABLE_VOLTAGE if previous_cw & CW_FAULT_RESET else CW_FAULT_RESET
    if state == State.SWITCH_ON_DISABLED:
        return CW_SHUTDOWN                     # transition 2
    if state == State.READY_TO_SWITCH_ON:
        return CW_SWITCH_ON                    # transition 3
    if state in (State.SWITCHED_ON, State.OPERATION_ENABLED):
        return CW_ENABLE_OPERATION             # transition 4 / hold
    if state == State.QUICK_STOP_ACTIVE:
        return CW_DISABLE_VOLTAGE              # transition 12 -> SWITCH ON DISABLED, then up again
    return CW_DISABLE_VOLTAGE                  # NOT_READY / UNKNOWN: wait


def safe_step(state: State) -> int:
    """Controlword of the safe state: quick stop from any powered state (drives then hold zero torque)."""
    if state in (State.OPERATION_ENABLED, State.QUICK_STOP_ACTIVE, State.SWITCHED_ON, State.READY_TO_SWITCH_ON):
        return CW_QUICK_STOP
    return CW_DISABLE_VOLTAGE


class DriveStateMachine:
    """Drive-side CiA 402 state machine (for the emulator): reacts to controlwords, reports a statusword.

    Quick stop option code 5/6 behaviour: the drive stays in QUICK STOP ACTIVE with zero torque until the
    controlword disables voltage (transition 12) or re-enables operation (transition 16).
    """

    def __init__(self) -> None:
        self.state = State.SWITCH_ON_DISABLED
        self._last_cw = 0
        self.fault_active = False   # the fault condition itself (cleared by the emulator, not by the master)

    def reset(self) -> None:
        self.state = State.SWITCH_ON_DISABLED
        self._last_cw = 0
        self.fault_active = False

    def fault(self) -> None:
        self.fault_active = True
        self.state = State.FAULT

    def controlword(self, cw: int) -> None:
        rising_reset = bool(cw & CW_FAULT_RESET) and not (self._last_cw & CW_FAULT_RESET)
        self._last_cw = cw
        s = self.state
        ev = cw & 0x000F
        enable_voltage = bool(cw & 0x2)
        quick_stop = not (cw & 0x4)
        if s in FAULT_STATES:
            if rising_reset and not self.fault_active:
                self.state = State.SWITCH_ON_DISABLED     # transition 15
            return
        if not enable_voltage:
            self.state = State.SWITCH_ON_DISABLED         # transitions 7, 9, 10, 12
            return
        if s == State.QUICK_STOP_ACTIVE:
            if ev == CW_ENABLE_OPERATION:
                self.state = State.OPERATION_ENABLED      # transition 16
            return
        if quick_stop:
            self.state = (State.QUICK_STOP_ACTIVE if s == State.OPERATION_ENABLED   # transition 11
                          else State.SWITCH_ON_DISABLED)                           # transition 7/10
            return
        if s == State.SWITCH_ON_DISABLED and ev & 0x7 == CW_SHUTDOWN:
            self.state = State.READY_TO_SWITCH_ON         # 2
        elif s == State.READY_TO_SWITCH_ON and ev == CW_SWITCH_ON:
            self.state = State.SWITCHED_ON                # 3
        elif s == State.READY_TO_SWITCH_ON and ev == CW_ENABLE_OPERATION:
            self.state = State.OPERATION_ENABLED          # 3 + 4
        elif s == State.SWITCHED_ON and ev == CW_ENABLE_OPERATION:
            self.state = State.OPERATION_ENABLED          # 4
        elif s == State.SWITCHED_ON and ev == CW_SHUTDOWN:
            self.state = State.READY_TO_SWITCH_ON         # 6
        elif s == State.OPERATION_ENABLED and ev == CW_SWITCH_ON:
            self.state = State.SWITCHED_ON                # 5
        elif s == State.OPERATION_ENABLED and ev == CW_SHUTDOWN:
            self.state = State.READY_TO_SWITCH_ON         # 8

    @property
    def statusword(self) -> int:
        base = {
            State.NOT_READY: 0x0000, State.SWITCH_ON_DISABLED: 0x0040, State.READY_TO_SWITCH_ON: 0x0021,
            State.SWITCHED_ON: 0x0023, State.OPERATION_ENABLED: 0x0027, State.QUICK_STOP_ACTIVE: 0x0007,
            State.FAULT_REACTION_ACTIVE: 0x000F, State.FAULT: 0x0008,
        }[self.state]
        if self.state not in (State.NOT_READY, State.SWITCH_ON_DISABLED, State.FAULT):
            base |= SW_VOLTAGE_ENABLED
        if self.state in (State.READY_TO_SWITCH_ON, State.SWITCHED_ON, State.OPERATION_ENABLED):
            base |= SW_QUICK_STOP
        return base | SW_REMOTE

    @property
    def torque_enabled(self) -> bool:
        return self.state == State.OPERATION_ENABLED

"""The CiA 402 drive state machine: states from the statusword, controlwords for the transitions."""
from __future__ import annotations

from enum import Enum


class State(str, Enum):
    NOT_READY = "not ready to switch on"
    SWITCH_ON_DISABLED = "switch on disabled"
    READY_TO_SWITCH_ON = "ready to switch on"
    SWITCHED_ON = "switched on"
    OPERATION_ENABLED = "operation enabled"
    QUICK_STOP_ACTIVE = "quick stop active"
    FAULT_REACTION_ACTIVE = "fault reaction active"
    FAULT = "fault"


# (mask, value) of the statusword for each state (CiA 402, table of the state bits).
_PATTERNS = (
    (0x4F, 0x00, State.NOT_READY),
    (0x4F, 0x40, State.SWITCH_ON_DISABLED),
    (0x6F, 0x21, State.READY_TO_SWITCH_ON),
    (0x6F, 0x23, State.SWITCHED_ON),
    (0x6F, 0x27, State.OPERATION_ENABLED),
    (0x6F, 0x07, State.QUICK_STOP_ACTIVE),
    (0x4F, 0x0F, State.FAULT_REACTION_ACTIVE),
    (0x4F, 0x08, State.FAULT),
)

SHUTDOWN = 0x06
SWITCH_ON = 0x07
ENABLE_OPERATION = 0x0F
DISABLE_VOLTAGE = 0x00
QUICK_STOP = 0x02
FAULT_RESET = 0x80

FAULT_BIT = 0x08


def state_of(statusword: int) -> State:
    """The state a statusword reports."""
    for mask, value, state in _PATTERNS:
        if statusword & mask == value:
            return state
    return State.NOT_READY


def next_controlword_to_enable(state: State) -> int | None:
    """The controlword that moves `state` one step towards Operation Enabled (None: there already)."""
    return {
        State.SWITCH_ON_DISABLED: SHUTDOWN,
        State.READY_TO_SWITCH_ON: SWITCH_ON,
        State.SWITCHED_ON: ENABLE_OPERATION,
        State.QUICK_STOP_ACTIVE: DISABLE_VOLTAGE,
        State.NOT_READY: None,
        State.OPERATION_ENABLED: None,
    }.get(state)

"""Drive parameters by name: look-up in the object dictionary (the EDS), units, range checks.

A name is the EDS ParameterName, any case, spaces and dashes as underscores;
a sub-object is ``record.sub``, e.g. ``statusword``, ``MOTOR_TORQ_CONST``,
``setpoint_buffer.buffer_level``, ``gear_ratio.motor_revolutions``; a record's
name alone (``ICTRL_MODEL``) is all its sub-objects (`ParameterTable.record`). An
index ``0x6041`` or ``0x2200:2`` works too. Values are the drive's own units
(`Parameter.unit`); the drive's scaling objects turn them into SI (drives/scaling.py).
"""
from __future__ import annotations

import configparser
import difflib
import math
import re
from dataclasses import dataclass

import canopen
from canopen.objectdictionary import ODArray, ODRecord, ODVariable, datatypes

from drives.errors import ParameterNameError, ParameterValueError

# Units of the objects of drives/PROTOCOL.md, by index (the EDS has no unit field).
UNITS = {
    0x1006: "us", 0x1016: "ms", 0x1017: "ms",
    0x2000: "Nm/A", 0x2001: "1/s", 0x2002: "A s/rad", 0x2003: "s", (0x2004, 1): "1/s", (0x2004, 2): "rad/s",
    (0x2004, 3): "rad/s", (0x2004, 4): "rad/s", 0x2005: "kg m^2", 0x2006: "Nm", 0x2007: "ms",
    (0x2200, 1): "setpoints", (0x2200, 2): "setpoints", (0x2200, 4): "setpoints", (0x2200, 6): "drive cycles",
    0x2201: "increments", (0x2300, 3): "x 0.1 ms", (0x2300, 4): "samples", (0x2300, 5): "samples",
    0x6062: "increments", 0x6064: "increments", 0x6065: "increments", 0x6066: "ms", 0x6067: "increments",
    0x606C: "increments/s", 0x6071: "per mille of rated torque", 0x6072: "per mille of rated torque",
    0x6074: "per mille of rated torque", 0x6075: "mA", 0x6076: "mNm", 0x6077: "per mille of rated torque",
    0x6078: "per mille of rated current", 0x607A: "increments", 0x607F: "increments/s",
    0x6084: "increments/s^2", 0x6085: "increments/s^2", 0x60B1: "increments/s",
    0x60B2: "per mille of rated torque", 0x60F4: "increments",
}

_INTEGER_RANGES = {
    datatypes.INTEGER8: (-2**7, 2**7 - 1), datatypes.INTEGER16: (-2**15, 2**15 - 1),
    datatypes.INTEGER32: (-2**31, 2**31 - 1), datatypes.UNSIGNED8: (0, 2**8 - 1),
    datatypes.UNSIGNED16: (0, 2**16 - 1), datatypes.UNSIGNED32: (0, 2**32 - 1),
}


def normalise(name: str) -> str:
    """`Position actual value` -> `position_actual_value`; the dot of `record.sub` stays."""
    return ".".join(re.sub(r"[^0-9a-z]+", "_", part.strip().lower()).strip("_") for part in name.split("."))


@dataclass(frozen=True)
class Parameter:
    """One object of the dictionary, as the user names it."""

    name: str
    index: int
    subindex: int
    variable: ODVariable
    limits: tuple[float | None, float | None] = (None, None)   # EDS LowLimit, HighLimit

    @property
    def unit(self) -> str:
        return UNITS.get((self.index, self.subindex), UNITS.get(self.index, ""))

    @property
    def writable(self) -> bool:
        return self.variable.writable

    @property
    def is_number(self) -> bool:
        return self.variable.data_type in _INTEGER_RANGES or self.variable.data_type in (datatypes.REAL32, datatypes.REAL64)

    @property
    def address(self) -> str:
        return f"0x{self.index:04X}:{self.subindex}"

    def format(self, value) -> str:
        """`value unit`, REAL32 to its 7 significant digits."""
        text = f"{value:.7g}" if isinstance(value, float) else str(value)
        return f"{text} {self.unit}".rstrip()

    def range(self) -> tuple[float, float]:
        """The allowed values: the EDS LowLimit/HighLimit within the data type's range."""
        low, high = _INTEGER_RANGES.get(self.variable.data_type, (-math.inf, math.inf))
        eds_low, eds_high = self.limits
        if eds_low is not None:
            low = max(low, eds_low)
        if eds_high is not None:
            high = min(high, eds_high)
        return low, high

    def check(self, value):
        """The value to write, checked: type, range, access. Raises `ParameterValueError` naming it."""
        if not self.writable:
            raise ParameterValueError(self.name, value, f"is read-only ({self.address})")
        if not self.is_number:
            if self.variable.data_type == datatypes.VISIBLE_STRING and isinstance(value, str):
                return value
            raise ParameterValueError(self.name, value, f"cannot be written by name ({self.address} is not a number)")
        return self.within_range(parse_number(self, value))

    def within_range(self, value):
        """The number `value` if `range()` allows it; else `ParameterValueError` naming it and the range."""
        low, high = self.range()
        if not low <= value <= high:
            raise ParameterValueError(self.name, value, f"must be in [{low:g}, {high:g}] {self.unit}".rstrip())
        return value


def parse_number(parameter: Parameter, value):
    """An int for integer objects, a float for REAL ones; text like '0x10' or '2.5' is parsed."""
    integer = parameter.variable.data_type in _INTEGER_RANGES
    if isinstance(value, str):
        text = value.strip()
        try:
            value = int(text, 0) if integer else float(text)
        except ValueError:
            kind = "an integer" if integer else "a number"
            raise ParameterValueError(parameter.name, text, f"must be {kind}") from None
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterValueError(parameter.name, value, "must be a number")
    if integer:
        if isinstance(value, float) and not value.is_integer():
            raise ParameterValueError(parameter.name, value, "must be an integer")
        return int(value)
    if not math.isfinite(value):
        raise ParameterValueError(parameter.name, value, "must be finite")
    return float(value)


def eds_limits(eds_path) -> dict[tuple[int, int], tuple[float | None, float | None]]:
    """LowLimit/HighLimit of every object of an EDS file, as numbers (canopen skips REAL limits)."""
    parser = configparser.ConfigParser()
    parser.optionxform = str
    parser.read(eds_path)
    limits = {}
    for section in parser.sections():
        match = re.fullmatch(r"([0-9A-Fa-f]{4})(?:sub([0-9A-Fa-f]+))?", section)
        if match:
            key = (int(match.group(1), 16), int(match.group(2) or "0", 16))
            limits[key] = tuple(_number(parser[section].get(k)) for k in ("LowLimit", "HighLimit"))
    return limits


def _number(text: str | None) -> float | None:
    if text is None or not text.strip():
        return None
    try:
        return int(text, 0)
    except ValueError:
        return float(text)


class ParameterTable:
    """All named objects of one object dictionary (read from an EDS file)."""

    def __init__(self, eds_path, node_id: int = 1):
        self.od = canopen.import_od(str(eds_path), node_id)
        self._limits = eds_limits(eds_path)
        od = self.od
        self.by_name: dict[str, Parameter] = {}
        self.by_address: dict[tuple[int, int], Parameter] = {}
        self.records: dict[str, list[Parameter]] = {}   # a record's name -> its sub-objects, by subindex
        sub_names: dict[str, list[ODVariable]] = {}
        for obj in od.values():
            if isinstance(obj, ODVariable):
                self._add(normalise(obj.name), obj)
            elif isinstance(obj, (ODRecord, ODArray)):
                for sub in obj.values():
                    self._add(f"{normalise(obj.name)}.{normalise(sub.name)}", sub)
                    sub_names.setdefault(normalise(sub.name), []).append(sub)
                    self.records.setdefault(normalise(obj.name), []).append(self.by_address[(sub.index, sub.subindex)])
        # A sub-object's own name works alone when no other object has it (`buffer_level`).
        for name, subs in sub_names.items():
            if len(subs) == 1 and name not in self.by_name:
                self.by_name[name] = self.by_address[(subs[0].index, subs[0].subindex)]

    def _add(self, name: str, variable: ODVariable) -> None:
        limits = self._limits.get((variable.index, variable.subindex), (None, None))
        parameter = Parameter(name, variable.index, variable.subindex, variable, limits)
        self.by_name.setdefault(name, parameter)
        self.by_address[(variable.index, variable.subindex)] = parameter

    def find(self, name: str) -> Parameter:
        """The parameter called `name` (or at `0xIIII[:S]`); `ParameterNameError` if there is none."""
        address = re.fullmatch(r"\s*0x([0-9a-fA-F]{1,4})(?::(\d+))?\s*", name)
        if address:
            key = (int(address.group(1), 16), int(address.group(2) or 0))
            if key in self.by_address:
                return self.by_address[key]
        elif normalise(name) in self.by_name:
            return self.by_name[normalise(name)]
        close = difflib.get_close_matches(normalise(name), self.by_name, n=3)
        hint = f" (did you mean {', '.join(close)}?)" if close else " (`axisrig drives get NODE list` shows all)"
        raise ParameterNameError("parameter", name, f"no such object in the drive's dictionary{hint}")

    def record(self, name: str) -> list[Parameter]:
        """The sub-objects of the record (or array) called `name` (`ICTRL_MODEL`, any case); [] if none is."""
        return self.records.get(normalise(name), [])

    def names(self) -> list[str]:
        """Every parameter's full name (sub-objects as `record.sub`), sorted."""
        return sorted(p.name for p in self.by_address.values())

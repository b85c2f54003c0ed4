"""Pseudo-random binary sequences for excitation (thesis 3.2).

A maximum-length linear feedback shift register gives a +-1 sequence with
period 2^n - 1 and mean 1 / (2^n - 1), i.e. zero for practical purposes;
each bit is held for `hold` samples (thesis: 72 samples of 0.1 ms).
"""
from __future__ import annotations

import numpy as np

from ident.errors import ExperimentConfigError

# Feedback taps (1-based) of maximum-length Fibonacci LFSRs.
TAPS = {7: (7, 6), 9: (9, 5), 10: (10, 7), 11: (11, 9), 15: (15, 14), 17: (17, 14)}
REGISTER_BITS = 11   # the default register: period 2047 bits


def prbs_bits(count: int, register_bits: int = REGISTER_BITS, seed: int = 1) -> np.ndarray:
    """count values of +-1 from the LFSR of register_bits bits started at state `seed` (1..2^n-1)."""
    if register_bits not in TAPS:
        raise ExperimentConfigError(f"register_bits is {register_bits}; it must be one of {sorted(TAPS)}")
    period = 2**register_bits - 1
    if not 1 <= seed <= period:
        raise ExperimentConfigError(f"seed is {seed}; it must lie in 1..{period} for a {register_bits}-bit register")
    first, second = TAPS[register_bits]
    state = seed
    out = np.empty(count)
    for index in range(count):
        bit = ((state >> (first - 1)) ^ (state >> (second - 1))) & 1
        state = ((state << 1) | bit) & period
        out[index] = 1.0 if bit else -1.0
    return out


def prbs(samples: int, hold: int = 72, register_bits: int = REGISTER_BITS, seed: int = 1) -> np.ndarray:
    """Normalised PRBS of `samples` values +-1, each bit held `hold` samples."""
    if samples < 1 or hold < 1:
        raise ExperimentConfigError(f"samples {samples} and hold {hold} must be >= 1")
    bits = prbs_bits(-(-samples // hold), register_bits, seed)
    return np.repeat(bits, hold)[:samples]

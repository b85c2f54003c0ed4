"""PRBS identification session (thesis 3.2, 4.5): excite, record, fit LS and IV, validate, choose.

Excitation: the PRBS as a torque offset in the drive's buffered stream,

    tau_offset = tau_amp * prbs    (each bit held 72 samples of 0.1 ms = 18 drive cycles)

while the drive's own position loop holds the arm at theta_rest. The thesis
(Eq. 3.1) closed a weak spring k (theta - theta_rest) on the host once per bit;
that needs the drive to wait for the host between bits. A drive that runs in
real time runs on between the host's SDOs, and the host's loop ran the arm away.
The whole sequence is known ahead, so it goes into the stream ahead of time; the
drive applies one value per cycle on its own clock, its position loop does the
centering, and its following-error supervision stops a runaway. The drive's
trace records torque reference (the loop's output plus the offset) and actual
torque at 0.1 ms from the stream's start; those are u and y (the current loop
is identified from what the drive applied, not from what was asked).

The centering must not cancel the excitation. The drive's speed loop returns the
offset to the torque reference as its sensitivity 1 / (1 + L), L ~ w_c / (j w)
with crossover w_c = K g^2 / J (K its gain, motor torque per motor speed; g the
gear; J the arm's inertia). On the upper arms (J 0.22, w_c ~ 150 rad/s) that
leaves 0.9 of the offset at the current loop's slow pole (~300 rad/s); on the
light axis 4 (J 0.0225) the same gain gives w_c ~ 1500 rad/s and leaves a
quarter, and the slow pole, seen through a sixteenth of the input power against
the same torque noise, scattered 1.5 % rms over seeds (3.1 % at worst of 16 on
the plant alone; 3.9 % at worst of 12 sessions) against 0.9 % on the upper arms.
The thesis centred with a weak spring (Eq. 3.1) for the same reason. So for the
records the speed gain is lowered, where it is higher, to put w_c at
`speed_crossover_rad_s` (from the rig file's inertia, known before the session
identifies it; the upper arms keep the drive's gain) and the drive's own gain is
restored after, also when the experiment fails. At 400 rad/s (0.7 of the offset
left at 320 rad/s) axis 4's slow pole scatters 1.1 % rms (2.0 % at worst of 16);
lower buys little (0.9 % at 120 rad/s) and lets the arm swing further against
the drive's following-error window (0.058 rad): axis 4's swing is 0.011 rad at
the drive's gain, 0.036 rad at 400 rad/s, 0.16 rad at 120 rad/s. Records twice
as long would give the same variance, at twice the session's PRBS time on every
axis (most of the demo's time is the PRBS fits) and with the cause left in place;
a larger amplitude leaves the 0.5 Nm up to which the thesis found the loop linear.

As in the thesis: LS of orders 1..4 and 30 on record 1, IV of orders 1..3
with instruments from the order-30 model on record 2 (refined by prefiltering,
ident/iv.py), every model validated on record 3; the chosen model
(`current_loop_model`) is the lowest-order IV model with a continuous
equivalent, fitting within FIT_TOLERANCE of the best, whose cross-correlation test passes.
"""
from __future__ import annotations

from contextlib import contextmanager
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from drives.stream import TRACE_MAX_SAMPLES
from ident.arx import fit_ls
from ident.errors import BadDataError, ExperimentConfigError, SingularRegressionError
from ident.experiment_axis import TRACE_COLUMNS, ExperimentAxis, Progress, no_progress
from ident.iv import INSTRUMENT_ORDER, fit_iv
from ident.prbs import REGISTER_BITS, prbs_bits
from ident.recording import RecordingWriter, read_recording
from ident.report import model_dict, validation_dict
from ident.signals import aligned, checked_signals
from ident.validation import validate

COMMAND_COLUMNS = ["t_s", "prbs", "tau_offset_nm", "theta_target_rad"]  # per bit, as streamed
FIT_TOLERANCE = 0.5        # percentage points of fit within which the lower order is preferred
TAIL_S = 0.02  # held without offset after the PRBS: the trace is full when the stream ends, also in real time


@dataclass(frozen=True)
class PrbsSettings:
    amplitude_nm: float = 0.5          # tau_amp (motor torque)
    hold_samples: int = 72             # samples of sample_time_s per PRBS bit
    sample_time_s: float = 1e-4        # trace sample time
    samples: int = 20000               # per record (2 s at 0.1 ms)
    records: int = 3                   # thesis: three series at 0.5 Nm
    seed: int = 1                      # LFSR start state of record 1 (record i: seed + i - 1)
    tau_limit_nm: float = 2.0          # the offset must stay below this (room for the position loop)
    speed_crossover_rad_s: float = 400.0   # the drive's speed loop at most this fast during the records

    def checked(self, cycle_s: float) -> int:
        """Drive cycles per PRBS bit, or ExperimentConfigError."""
        if not self.amplitude_nm > 0 or not self.tau_limit_nm > self.amplitude_nm:
            raise ExperimentConfigError(
                f"amplitude_nm {self.amplitude_nm} must be > 0 and below tau_limit_nm {self.tau_limit_nm}")
        if not self.speed_crossover_rad_s > 0:
            raise ExperimentConfigError(f"speed_crossover_rad_s {self.speed_crossover_rad_s} must be > 0")
        if self.records < 2 or self.samples < 1000:
            raise ExperimentConfigError(f"records {self.records} must be >= 2 and samples {self.samples} >= 1000")
        cycles = self.hold_samples * self.sample_time_s / cycle_s
        if self.hold_samples < 1 or abs(cycles - round(cycles)) > 1e-9 or round(cycles) < 1:
            raise ExperimentConfigError(
                f"hold_samples {self.hold_samples} x sample_time_s {self.sample_time_s} must be a whole number "
                f"of drive cycles of {cycle_s} s")
        cycles_per_bit = int(round(cycles))
        traced = self.traced_samples(cycle_s, cycles_per_bit)
        if traced > TRACE_MAX_SAMPLES:   # else the drive refuses the trace (0x2300:4) once the rig has started
            raise ExperimentConfigError(
                f"samples {self.samples} per record: with the {TAIL_S:g} s tail the drive would trace {traced} "
                f"samples of {self.sample_time_s:g} s; its trace holds {TRACE_MAX_SAMPLES}")
        period = 2**REGISTER_BITS - 1
        if not 1 <= self.seed <= period - self.records + 1:   # record i starts the register at seed + i - 1
            raise ExperimentConfigError(f"seed {self.seed} with records {self.records} must lie in "
                                        f"1..{period - self.records + 1} (a {REGISTER_BITS}-bit register)")
        return cycles_per_bit

    def record_cycles(self, cycles_per_bit: int) -> int:
        """Drive cycles of one record's PRBS: samples, rounded up to whole cycles."""
        return -(-self.samples * cycles_per_bit // self.hold_samples)

    def traced_samples(self, cycle_s: float, cycles_per_bit: int) -> int:
        """The trace samples of one record: its PRBS and the tail, as record_prbs streams them."""
        cycles = self.record_cycles(cycles_per_bit) + int(round(TAIL_S / cycle_s))
        return int(round(cycles * cycle_s / self.sample_time_s))


def record_prbs(axis: ExperimentAxis, settings: PrbsSettings, out_dir: str | Path,
                progress: Progress = no_progress) -> list[Path]:
    """Run settings.records PRBS records; returns the trace CSV paths (columns TRACE_COLUMNS).

    Each record's commands (one row per bit) are written before it is streamed: they are
    the plan, whole; the trace is what the drive applied and measured."""
    cycles_per_bit = settings.checked(axis.cycle_s)
    cycles = settings.record_cycles(cycles_per_bit)
    bits_per_record = -(-cycles // cycles_per_bit)
    theta_rest, _ = axis.state()
    paths = []
    with softened_speed_loop(axis, settings.speed_crossover_rad_s, theta_rest) as gains:
        for record in range(settings.records):
            name = f"prbs_{record + 1}"
            meta = {**asdict(settings), "experiment": "prbs", "record": record + 1, "theta_rest_rad": theta_rest,
                    **gains}
            bits = prbs_bits(bits_per_record, seed=settings.seed + record)
            with RecordingWriter(out_dir, f"{name}_commands", COMMAND_COLUMNS, meta) as commands:
                for index, bit in enumerate(bits):
                    commands.append({"t_s": index * cycles_per_bit * axis.cycle_s, "prbs": bit,
                                     "tau_offset_nm": settings.amplitude_nm * bit, "theta_target_rad": theta_rest})
                tail = np.zeros(int(round(TAIL_S / axis.cycle_s)))
                tau = np.concatenate((settings.amplitude_nm * np.repeat(bits, cycles_per_bit)[:cycles], tail))
                trace = axis.follow(np.full(len(tau), theta_rest), tau, trace_sample_s=settings.sample_time_s)
            trace = {column: values[:settings.samples] for column, values in trace.items()}
            with RecordingWriter(out_dir, name, TRACE_COLUMNS, meta) as writer:
                writer.append(trace)
            paths.append(writer.csv_path)
            progress(record + 1, settings.records)
    return paths


@contextmanager
def softened_speed_loop(axis: ExperimentAxis, crossover_rad_s: float, theta_rad: float):
    """The drive's speed gain lowered to crossover_rad_s x J / g^2 where it is higher (module doc), the
    drive's own restored on leaving; yields both gains (Nm s/rad, motor side) for the recordings' settings."""
    drive_gain = axis.speed_gain_nm_s_per_rad()
    gain = min(drive_gain, crossover_rad_s * axis.model_inertia_kg_m2(theta_rad) / axis.gear**2)
    axis.set_speed_gain_nm_s_per_rad(gain)
    try:
        yield {"drive_speed_gain_nm_s_per_rad": drive_gain, "speed_gain_nm_s_per_rad": gain}
    finally:
        axis.set_speed_gain_nm_s_per_rad(drive_gain)


def io_of(path: str | Path) -> tuple[np.ndarray, np.ndarray, int]:
    """(u, y, lead) = (torque reference, actual torque, Nm) of a trace recording, aligned so
    that y[k] is the torque at the start of u[k]'s sample (see signals.output_lead)."""
    data, _ = read_recording(path)
    return aligned(*checked_signals(data["tau_ref_nm"], data["tau_nm"], str(path)))


def fit_prbs(paths: list[Path], h: float, ls_orders=(1, 2, 3, 4, INSTRUMENT_ORDER), iv_orders=(1, 2, 3)):
    """The thesis' fits on records 1 and 2, validated on the last record.

    Returns (JSON-ready report, every Validation, the chosen Validation).
    """
    (u1, y1, lead), (u2, y2, _), (uv, yv, _) = io_of(paths[0]), io_of(paths[1]), io_of(paths[-1])
    models, refused = [], []
    fits = [("ls", order, lambda n: fit_ls(u1, y1, n)) for order in ls_orders]
    fits += [("iv", order, lambda n: fit_iv(u1, y1, n, u2, y2)) for order in iv_orders]
    for method, order, fit in fits:
        try:
            models.append(fit(order))
        except SingularRegressionError as error:
            # e.g. noise-free data of a second-order loop: order 3 has a cancelling pole-zero pair
            refused.append({"method": method, "order": order, "error": str(error)})
    validations = [validate(model, uv, yv) for model in models]
    report = {"h": h, "records": [str(p) for p in paths], "output_lead_samples": lead, "models": [],
              "refused": refused}
    for validation in validations:
        entry = model_dict(validation.model, h)
        entry["tests"] = validation_dict(validation)
        report["models"].append(entry)
    entry, why = current_loop_model(report["models"])
    report["chosen"] = {"method": entry["method"], "order": entry["order"], "because": why}
    chosen = next(v for v in validations if (v.model.method, v.model.order) == (entry["method"], entry["order"]))
    return report, validations, chosen


def current_loop_model(models: list[dict]) -> tuple[dict, str]:
    """The IV model (of fit_prbs' report) the current loop gets, and why: the lowest order whose
    cross-correlation test passes at 99 % (thesis 4.5: a right model's residual need not be white
    under coloured noise, but it must not depend on the input) among those within FIT_TOLERANCE of
    the best fit (the refined IV order 1 of a second-order loop can pass the test at 63 % fit against
    96 %), else the lowest order within FIT_TOLERANCE of the best fit (a higher order that fits no
    better is not more right); only models with a continuous equivalent (the stream's torque lead needs G(s))."""
    iv = [m for m in models if m["method"] == "iv" and "poles" in m["continuous"]]
    if not iv:
        raise BadDataError("no IV model of the current loop has a continuous equivalent; record longer or more")
    best = max(m["tests"]["fit_percent"] for m in iv)
    close = [m for m in iv if m["tests"]["fit_percent"] >= best - FIT_TOLERANCE]
    passing = [m for m in close if m["tests"]["crosscorr_pass_99"]]
    if passing:
        return min(passing, key=lambda m: m["order"]), "the lowest-order IV model passing the cross-correlation test"
    return min(close, key=lambda m: m["order"]), (f"no IV model passed the cross-correlation test: the lowest-order "
                                                  f"one within {FIT_TOLERANCE:g} % of the best fit")


def chosen_entry(report: dict) -> dict:
    """The entry of fit_prbs' report["models"] that its report["chosen"] names."""
    chosen = report["chosen"]
    return next(m for m in report["models"] if (m["method"], m["order"]) == (chosen["method"], chosen["order"]))


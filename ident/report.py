"""Plain-dict summaries of fits and d2c (for --json and report files), and the fit of CSV files."""
from __future__ import annotations

import numpy as np

from ident.arx import ArxModel, check_order, fit_ls
from ident.d2c import ContinuousModel, d2c_zoh
from ident.errors import BadDataError, NoContinuousModelError
from ident.iv import INSTRUMENT_ORDER, fit_iv
from ident.signals import aligned, checked_signals, load_columns
from ident.validation import Validation, validate


def numbers(values) -> list:
    """Roots as JSON: a float for a real root, [re, im] for a complex one."""
    out = []
    for value in np.atleast_1d(values):
        value = complex(value)
        out.append(value.real if abs(value.imag) <= 1e-12 * max(1.0, abs(value)) else [value.real, value.imag])
    return out


def continuous_dict(model: ContinuousModel) -> dict:
    return {
        "num": model.num.tolist(),
        "den": model.den.tolist(),
        "poles": numbers(model.poles),
        "zeros": numbers(model.zeros),
        "gain": model.gain,
    }


def model_dict(model: ArxModel, h: float, output_scale: float = 1.0) -> dict:
    """Discrete model, its continuous ZOH equivalent (or why there is none), residual std, covariance."""
    try:
        continuous = continuous_dict(d2c_zoh(model.b, model.a, h, scale=output_scale))
    except NoContinuousModelError as error:
        continuous = {"error": str(error)}
    return {
        "method": model.method,
        "order": model.order,
        "h": h,
        "a": model.a.tolist(),
        "b": model.b.tolist(),
        "poles_z": numbers(model.poles),
        "zeros_z": numbers(model.zeros),
        "dc_gain": model.dc_gain,
        "output_scale": output_scale,
        "continuous": continuous,
        "residual_std": model.residual_std,
        "covariance_max": float(np.max(np.abs(model.covariance))),
        "theta_std": np.sqrt(np.diag(model.covariance)).tolist(),
    }


def validation_dict(validation: Validation) -> dict:
    return {
        **validation.tests(),
        "fit_percent": validation.fit_percent,
        "residual_std": validation.residual_std,
    }


def fit_files(input_csv: str, h: float, method: str, order: int, instruments_csv: str | None = None,
              validate_csv: str | None = None, output_scale: float = 1.0,
              instrument_order: int = INSTRUMENT_ORDER, columns: tuple[str, str] = ("u", "y"),
              align: bool = False) -> dict:
    """Fit one model from CSV files (input and output columns, default u, y) and summarise it.

    ls: least squares on input. iv: the high-order instrument model from
    input, the IV estimate on the instruments file (the input itself when
    none is given). Tests on the validation file, else on the fit data.
    align: move y one sample later where it already responds to the same
    sample's u (signals.output_lead; e.g. sim_bus traces); reported per file.
    """
    if not (np.isfinite(h) and h > 0):
        raise BadDataError(f"h is {h!r}; the sample time must be a positive number of seconds")
    if method not in ("ls", "iv"):
        raise BadDataError(f"method is {method!r}; it must be 'ls' or 'iv'")
    leads = {}

    def load(path: str) -> tuple[np.ndarray, np.ndarray]:
        u, y = checked_signals(*load_columns(path, list(columns)), name=path)
        check_order(u, order, path)
        if not align:
            return u, y
        u, y, leads[path] = aligned(u, y)
        return u, y

    u, y = load(input_csv)
    if method == "ls":
        model = fit_ls(u, y, order, input_csv)
        fit_data = (u, y)
    else:
        second = load(instruments_csv) if instruments_csv else (u, y)
        model = fit_iv(u, y, order, *second, instrument_order=instrument_order)
        fit_data = second
    check_data = load(validate_csv) if validate_csv else fit_data
    validation = validate(model, *check_data)
    result = model_dict(model, h, output_scale)
    result["validated_on"] = validate_csv or "fit data (no --validate file)"
    result["tests"] = validation_dict(validation)
    if align:
        result["output_lead_samples"] = leads
    return result

"""rotormix from Python: the diagnosis of a flight against its model, PX4 ULog conversion and
thrust-stand fits, with the same results as the ``rotormix`` command line.

Units and frames are the tool's: SI units; body frame x forward, y left, z up; world z up.
"""

import io
import json

from . import _native

__all__ = ["diagnose", "convert", "fit_rotor"]


def diagnose(path, model=None):
    """The diagnosis report of a recording as a dict (spec section 3, as ``rotormix diagnose --json``).

    ``path`` is a recording CSV (``model`` is then its vehicle model TOML) or a PX4 ULog (``.ulg``,
    diagnosed against ``model`` or else the nominal model from its own parameters). Raises
    ``ValueError`` with the file, line and column for a recording or model it cannot use.
    """
    return json.loads(_native.diagnose_json(str(path), None if model is None else str(model)))


def convert(ulg, kind="pandas"):
    """A PX4 ULog as a recording table (spec section 1): one row per sample, columns ``t``, ``u1``..,
    ``gyro_x``.., ``acc_x``.., ``q_w``.., and ``pos_x``.., ``vel_x``.., ``vbat``, ``w1``.. where logged.

    ``kind`` is ``"pandas"`` (a DataFrame) or ``"arrow"`` (a pyarrow Table).
    """
    text = _native.convert_csv(str(ulg))
    if kind == "arrow":
        import pyarrow.csv

        return pyarrow.csv.read_csv(io.BytesIO(text.encode()), read_options=pyarrow.csv.ReadOptions())
    if kind == "pandas":
        import pandas

        return pandas.read_csv(io.StringIO(text), comment="#")
    raise ValueError(f"kind must be 'pandas' or 'arrow', not {kind!r}")


def fit_rotor(path, columns=None, u_range=None, rotors=1.0):
    """The thrust-stand fit of a stand file as a dict: ``thrust`` and ``torque`` (eqs. 3-4:
    coefficients [k2, k1, k0] over the normalized command u and RMS residual), ``kappa`` (m),
    ``battery_sag_exponent``, ``rows``, ``u_span`` and ``autopilots`` (PX4, ArduPilot, Betaflight
    settings in each one's curve form, with the largest deviation from the fit, N).

    ``columns`` and ``u_range`` are as ``rotormix fit-rotor --columns/--u-range``.
    """
    return json.loads(_native.fit_rotor_json(str(path), columns, u_range, float(rotors)))

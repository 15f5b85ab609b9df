"""A delay as a whole number of control periods (internal module of :mod:`fl_drake.config`).

Shared by :meth:`fl_drake.config.SensingConfig.delay_steps` and :meth:`fl_drake.config.Disturbances.delay_steps`,
which differ only in their tolerance and the wording of their errors.
"""

from __future__ import annotations

from fl_drake import _validation as v

__all__ = ["whole_periods"]


def whole_periods(owner: str, delay_s: float, period_s: float, tolerance: float, *, relative: bool = False,
                  period_owner: str | None = None, period_label: str = "") -> int:
    """``delay_s`` in control periods, checked to be a whole number of them.

    Parameters
    ----------
    owner : str
        Config named in the error of a delay that is not whole (``"{owner}.delay_s: ..."``).
    delay_s : float
        The delay [s], >= 0 (already validated by the config).
    period_s : float
        Control period Tc [s], > 0 (validated here).
    tolerance : float
        Largest accepted ``|steps · Tc − delay_s|``: in seconds, or in periods with ``relative``.
    relative : bool
        ``tolerance`` is a fraction of Tc instead of an absolute time.
    period_owner : str, optional
        Owner named in the error of a wrong ``period_s`` (``"{period_owner}.period_s: ..."``); default ``owner``.
    period_label : str
        Text before the period in the error message, e.g. ``"Tc = "``.

    Raises
    ------
    ValueError
        ``"{owner}.delay_s: expected a whole number of control periods ({period_label}{Tc:g} s), received ..."``.
    """
    period = v.positive(owner if period_owner is None else period_owner, "period_s", period_s, unit="s")
    steps = round(delay_s / period)
    if abs(steps * period - delay_s) > (tolerance * period if relative else tolerance):
        raise v.fail(owner, "delay_s", f"a whole number of control periods ({period_label}{period:g} s)", delay_s)
    return int(steps)

"""Drag coefficients across the flow regimes: the Knudsen bridging function of the paper's Appendix A."""

import numpy as np
from scipy.special import erf

from tether_viz.constants import (
    CD_CONTINUUM,
    CD_FREE_MOLECULAR,
    KNUDSEN_CONTINUUM,
    KNUDSEN_FREE_MOLECULAR,
    KNUDSEN_MIDDLE,
)

_LOG_WIDTH = np.log(KNUDSEN_FREE_MOLECULAR) - np.log(KNUDSEN_CONTINUUM)
"""ΔKn = ln Kn_mol − ln Kn_con, the logarithmic width of the transition regime (eq. A2)."""
_SLOPE = np.sqrt(np.pi) / _LOG_WIDTH
_OFFSET = _SLOPE * np.log(KNUDSEN_MIDDLE)
_CD_MIDDLE = 0.5 * (CD_CONTINUUM + CD_FREE_MOLECULAR)
_CD_HALF_SPAN = 0.5 * (CD_FREE_MOLECULAR - CD_CONTINUUM)


def bridging(knudsen):
    """Return the bridging function Φ(Kn) of eq. (A2): 0 in continuum flow, 1 in free-molecular flow.

    Φ = ½ [1 + erf(√π / ΔKn · ln(Kn / Kn_mid))]; Kn = ∞ (vacuum) gives 1, Kn = 0 gives 0.

    >>> float(bridging(0.5))
    0.5
    """
    with np.errstate(divide="ignore"):  # Kn = 0 -> ln 0 = −∞ -> Φ = 0
        return _bridge(knudsen)


def _bridge(knudsen):
    return 0.5 + 0.5 * erf(_SLOPE * np.log(knudsen) - _OFFSET)


def pressure_drag_coefficient(knudsen):
    """Return C_D = C_con + Φ(Kn) (C_mol − C_con), eq. (A1): 1 in continuum, 2 in free-molecular flow.

    Kn must be > 0 (it is a mean free path over a length); Kn = ∞ gives C_mol.
    """
    return _CD_MIDDLE + _CD_HALF_SPAN * erf(_SLOPE * np.log(knudsen) - _OFFSET)

"""Colour of binned spectra with the CIE tables of the C++ code (client/colour): CIE 1931 2°
observer, D65, CIELAB and sRGB, each bin's value held over the whole bin.

A spectrum is an array of shape (bins,) or (N, bins) of reflectances over equal bins spanning
[min_nm, max_nm] (the default 380-780 nm is the sampling plan's).
"""

import numpy as np

from . import _gonio


def _range(db, min_nm, max_nm):
    if db is not None:
        info = db.info()
        return info["min_nm"], info["max_nm"]
    return min_nm, max_nm


def xyz(spectrum, min_nm=380.0, max_nm=780.0, db=None):
    """CIE XYZ under D65 with the white at Y = 100."""
    lo, hi = _range(db, min_nm, max_nm)
    return _gonio._xyz(np.asarray(spectrum, dtype=float), lo, hi)


def lab(spectrum, min_nm=380.0, max_nm=780.0, db=None):
    """CIELAB L*, a*, b* relative to the perfect reflector under D65."""
    lo, hi = _range(db, min_nm, max_nm)
    return _gonio._lab(np.asarray(spectrum, dtype=float), lo, hi)


def hue(spectrum, min_nm=380.0, max_nm=780.0, db=None):
    """CIELAB hue angle h_ab = atan2(b*, a*) in degrees, [0, 360)."""
    l = lab(spectrum, min_nm, max_nm, db)
    return np.degrees(np.arctan2(l[..., 2], l[..., 1])) % 360.0


def chroma(spectrum, min_nm=380.0, max_nm=780.0, db=None):
    """CIELAB chroma C*ab."""
    l = lab(spectrum, min_nm, max_nm, db)
    return np.hypot(l[..., 1], l[..., 2])


def srgb(spectrum, min_nm=380.0, max_nm=780.0, db=None, encode=True):
    """sRGB of a reflectance under D65: encoded (the transfer curve, clamped to [0, 1]) or, with
    encode=False, linear and unclipped."""
    lo, hi = _range(db, min_nm, max_nm)
    return _gonio._srgb(np.asarray(spectrum, dtype=float), lo, hi, encode)


def wavelength_colour(nm):
    """A displayable RGB for monochromatic light (for labelling curves)."""
    return _gonio._wavelength_colour(float(nm))

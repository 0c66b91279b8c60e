"""Sine and cosine together, for the batched kinematics.

numpy computes float64 ``sin`` and ``cos`` one element at a time through the C library
(about 15 ns each here), which is most of the time of a batched forward kinematics. The
same values come about three times faster from one range reduction and two short
polynomials evaluated over whole arrays:

    x = k pi/2 + r,  |r| <= pi/4,   sin r and cos r by their Taylor series to r^15 and r^16,

then the quadrant k mod 4 swaps and negates them. The truncation error is below 1e-16 on
|r| <= pi/4; the tests hold the result against ``np.sin`` and ``np.cos`` to 2e-16 for
angles up to 1e4 rad, far beyond any joint angle.

>>> s, c = sincos(np.array([0.0, np.pi / 6, 2.0]))
>>> np.allclose([s, c], [np.sin([0.0, np.pi / 6, 2.0]), np.cos([0.0, np.pi / 6, 2.0])], rtol=0, atol=1e-16)
True
"""
from math import factorial

import numpy as np

__all__ = ["sincos"]

# pi/2 split in two: the first part has 33 significant bits, so k * _PIO2_HI is exact for
# |k| < 2**20, and the second carries the next 53 bits.
_PIO2_HI = 1.5707963267341256e+00
_PIO2_LO = 6.0771005065061922e-11
_SIN = [(-1) ** n / factorial(2 * n + 1) for n in range(7, 0, -1)]   # r^15 ... r^3
_COS = [(-1) ** n / factorial(2 * n) for n in range(8, 1, -1)]       # r^16 ... r^4


_MAGIC = 1.5 * 2.0 ** 52     # adding and subtracting it rounds to the nearest integer
_SMALL = 256
_BLOCK = 1 << 15             # elements per pass: the temporaries stay in the cache


def sincos(x):
    """``(sin(x), cos(x))`` of a float array, elementwise, to within 2e-16 for |x| < 1e5."""
    x = np.asarray(x, dtype=float)
    if x.size <= _SMALL:                     # a few values: the C library's is quicker to call
        return np.sin(x), np.cos(x)
    flat = x.reshape(-1)
    sin, cos = np.empty_like(flat), np.empty_like(flat)
    for i in range(0, flat.size, _BLOCK):
        _block(flat[i:i + _BLOCK], sin[i:i + _BLOCK], cos[i:i + _BLOCK])
    return sin.reshape(x.shape), cos.reshape(x.shape)


def _block(x, sin, cos):
    k = x * (2.0 / np.pi)
    k += _MAGIC
    k -= _MAGIC
    r = k * _PIO2_HI
    np.subtract(x, r, out=r)
    r -= k * _PIO2_LO
    z = r * r
    s = np.full_like(z, _SIN[0])
    for c_ in _SIN[1:]:
        s *= z
        s += c_
    s *= z
    s *= r
    s += r                                   # sin r = r + r^3 (...)
    c = np.full_like(z, _COS[0])
    for c_ in _COS[1:]:
        c *= z
        c += c_
    c *= z
    c *= z
    z *= 0.5
    c -= z
    c += 1.0                                 # cos r = 1 - r^2/2 + r^4 (...)
    # quadrant q = k mod 4: (sin, cos) = (s, c), (c, -s), (-s, -c), (-c, s)
    with np.errstate(invalid="ignore"):     # NaN in, NaN out
        q = k.astype(np.int64)
    odd = (q & 1).astype(float)
    sign_s = 1.0 - (q & 2)
    q += 1
    sign_c = 1.0 - (q & 2)
    d = c - s
    d *= odd
    np.add(s, d, out=sin)
    sin *= sign_s
    np.subtract(c, d, out=cos)
    cos *= sign_c

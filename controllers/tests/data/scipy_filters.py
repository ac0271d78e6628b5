"""SciPy's designs of the CPM potentiometer's five low-pass filters (002 section 4.2), for
dut-adapters/tests/cpm_filters_scipy.rs.

Usage: scipy_filters.py FS_HZ CUTOFF_HZ [CUTOFF_HZ ...]

Each filter is 4th order, designed digital (`fs=`), so SciPy prewarps the analog prototype at
the cutoff and applies the bilinear transform, as cpm_filters.rs does. Ripple 0.1 dB and
stopband 60 dB are LabVIEW's defaults, the ones cpm_filters.rs uses. One line per filter:
`KIND CUTOFF b0 .. b4 a0 .. a4`, the transfer function's coefficients in z^-1 (a0 = 1), in
Python's round-trip float repr.
"""

import sys

from scipy import signal

ORDER = 4
RIPPLE_DB = 0.1
STOPBAND_DB = 60.0


def designs(fc, fs):
    yield "butterworth", signal.butter(ORDER, fc, fs=fs)
    yield "chebyshev", signal.cheby1(ORDER, RIPPLE_DB, fc, fs=fs)
    yield "inverse_chebyshev", signal.cheby2(ORDER, STOPBAND_DB, fc, fs=fs)
    # norm="mag": -3 dB at the cutoff (the filter's doc: "SciPy's norm='mag'").
    yield "bessel", signal.bessel(ORDER, fc, norm="mag", fs=fs)
    yield "elliptic", signal.ellip(ORDER, RIPPLE_DB, STOPBAND_DB, fc, fs=fs)


def main():
    fs = float(sys.argv[1])
    for arg in sys.argv[2:]:
        fc = float(arg)
        for kind, (b, a) in designs(fc, fs):
            b, a = b / a[0], a / a[0]
            print(kind, arg, " ".join(repr(float(v)) for v in list(b) + list(a)))


if __name__ == "__main__":
    main()

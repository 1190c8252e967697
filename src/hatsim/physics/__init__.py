"""Pure, vectorised physics of the articulated truck (SI units).

Every function here takes floats or numpy arrays and uses only arithmetic and numpy ufuncs, so
the same source serves the quasi-static model over whole routes and, compiled with numba, the
time-domain simulation kernel: one formula lives in one place.
"""

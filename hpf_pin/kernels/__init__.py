"""Compiled (numba) kernels of the control period's small-array algebra.

Each kernel is the one implementation of its formula: the Python classes call it, so
there is no second, slower copy of the maths. numba caches the compiled code next to
the modules (``cache=True``); the first run compiles it.
"""

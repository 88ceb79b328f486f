"""Benchmarks: each prints figures beside a reference measured in the same run.

Benchmarks may import rarbot.testing (stand-in models, synthetic buffers) as tests do; library
code may not (tests/python/test_testing_boundary.py checks it)."""

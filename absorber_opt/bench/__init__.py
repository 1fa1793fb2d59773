"""Benchmarks reported by ``absorber-opt bench``: FRF kernels and the design sweep."""

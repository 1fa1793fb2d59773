"""Shared test set-up: headless plotting, single-threaded BLAS for stable timings."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

# The thesis case study is a package in the top-level studies/ folder, found as data by
# the library (absorber_opt.report.case_packages); tests import it by name.
import sys as _sys
from pathlib import Path as _Path

_STUDIES = str(_Path(__file__).resolve().parents[1] / "studies")
if _STUDIES not in _sys.path:
    _sys.path.insert(0, _STUDIES)

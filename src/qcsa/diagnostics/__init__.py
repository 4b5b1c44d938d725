"""Diagnostics beside the paper's metrics: the admission funnel, calibration validity, what decides the worst ATE
and the runtime. They read the measures of :mod:`qcsa.metrics` (counts, factor quality, harm) and never change
the paper's P/R/FA definitions."""

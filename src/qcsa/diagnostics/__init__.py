"""Diagnostics beside the paper's metrics: factor quality, the admission funnel, calibration validity and
what decides the worst ATE. The paper's P/R/FA definitions (:mod:`qcsa.metrics`) are never changed here."""

"""QCSA: Query-Calibrated Segmental Admission for LiDAR loop closure in repetitive places."""

__version__ = "0.1.0"

"""Global LiDAR descriptors: one module per family behind a common interface."""

from qcsa.descriptors.base import Descriptor
from qcsa.descriptors.scan_context import ScanContext

__all__ = ["Descriptor", "ScanContext"]
